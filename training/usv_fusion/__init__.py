"""Training of MGNN-DANet, the USV fusion's target matcher (PyTorch; a training-only dependency)."""
