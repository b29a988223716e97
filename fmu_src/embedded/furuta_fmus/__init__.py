"""The project's FMU models, one folder each, in the manner of the Modelica Reference-FMUs.

May import the standard library, :mod:`furuta_fmi`, :mod:`furuta_model` and
:mod:`controllers`.  Embedded in the FMUs (installed as the package ``furuta_fmus``).

Each folder is named by its model identifier and holds what is particular to
that model:

``variables.py``
    its variable table (:class:`furuta_fmi.variables.VariableTable`), read by
    every edition, every build, the master and the CLI;
``model.py``
    what its FMI calls do (set-up, step, refusals), whatever the FMI version;
``readme.md``
    its documentation, shipped in the FMU under ``documentation/``;
``<Model>_ref.csv``
    its reference result, from a generator that does not run the FMU.
"""
