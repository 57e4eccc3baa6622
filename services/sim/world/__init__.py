"""The simulated camera world: seeded scene, actors, UAV and mast cameras, rendering, truth, export, live assets."""
