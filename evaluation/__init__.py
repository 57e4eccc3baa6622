"""Offline measurement of the platform's parts: no running service imports this package.

``inus eval detection|tracking|mot|usv`` (``evaluation.cli``) runs them: detection quality on labelled image
sets (``detection``), single- and multi-object tracking on OTB/UAV123 and MOT sequences (``tracking``), and
the USV fusion against its baselines on simulated harbour scenes (``usv_fusion``). Each part also holds the
readers, simulated data and scoring that only evaluation, training and the benchmarks use.
"""
