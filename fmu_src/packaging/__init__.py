"""The build steps of the FMUs (``python -m fmu_src.packaging.build``) and their cross-check.

May import anything (pythonfmu, fmpy as an importer, the embedded code); nothing embedded
imports it.

``build`` and ``annotate`` make the FMUs; the subpackage ``crosscheck`` writes
and checks their FMI cross-check bundle.
"""
