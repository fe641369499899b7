"""The FMI layer: everything that knows how an FMU looks or is called.

* :mod:`.model_description`: the one model-description reader, with one validation policy
  (used by ``run``, ``validate``, ``info``, ``check`` and SSP export alike), ``unit_of``,
  feedthrough from ModelStructure;
* :mod:`.units`: the one unit policy (FMI/Modelica unit syntax compared by dimension and factor);
* :mod:`.instance`: one instantiated FMU (fmpy's ``FMU2Slave``) with a logger, status checks and
  the raw entry points for the hot loop. fmpy's private API is used only there.
"""
