"""uavcosim_fmus: the quadrotor components (pure physics/control core, pythonfmu shells, FMU build)."""
