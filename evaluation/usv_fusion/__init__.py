"""USV fusion evaluation: simulated harbour pairs, scoring against their truth, the paper's tables and plots."""
