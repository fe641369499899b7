"""pythonfmu shells over uavcosim_fmus.core, one class per FMU."""
