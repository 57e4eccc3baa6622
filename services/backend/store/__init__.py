"""MongoDB access: one module per collection family, indexes and retention in ``schema``."""
