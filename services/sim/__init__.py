"""The simulated world: camera scenes (world/), the harbour (harbour/) and the live simulated assets."""
