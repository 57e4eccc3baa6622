"""Training of the platform's detectors (PyTorch; a training-only dependency)."""
