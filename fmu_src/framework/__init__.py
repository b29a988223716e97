"""The FMI framework of the project's FMUs: variable tables, the slave lifecycle, the adapters.

May import the standard library; :mod:`furuta_fmi.fmi2` also pythonfmu and
:mod:`furuta_fmi.fmi3` pythonfmu3, each imported only by the slaves of its FMI
version.  Embedded in every FMU (installed as the package ``furuta_fmi``).

=========================  ====================================================
module                     what it holds
=========================  ====================================================
:mod:`.variables`          :class:`Variable` and :class:`VariableTable`: the
                           declarative table each model folder
                           (``fmu_src/models/<Model>/``) fills in
:mod:`.lifecycle`          the slave lifecycle (an enum) and the rule every
                           step obeys (contiguous communication points)
:mod:`.fmi2`               FMI 2.0 Co-Simulation through pythonfmu, from a table
:mod:`.fmi3`               FMI 3.0 Co-Simulation and Model Exchange through
                           pythonfmu3, from a table
=========================  ====================================================

The model folders hold what differs between models (the table, what a step
does); the adapters apply the rules that do not, once for every model.  The C
framework of the native edition (``native/``) follows the same tables.
"""

#: The generating project, as every FMU names it (``author``, ``license``).
AUTHOR = "Furuta SMC+ANN co-simulation project"
LICENSE = "MIT"
