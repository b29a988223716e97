"""What goes into the FMUs (``embedded/``), and what builds and checks them (``packaging``).

May import nothing itself; each part has its own rule:

* ``fmu_src/embedded/``: the code packaged into the FMUs (the model package
  ``furuta_model``, the slaves and their shared support).  It must stand alone:
  standard library and pythonfmu only.  Installed as top-level modules, so the
  master and the controllers import ``furuta_model`` directly.
* ``fmu_src.packaging``: the build steps (pythonfmu, completion of the
  modelDescription).  They may import anything; nothing embedded imports them.
"""
