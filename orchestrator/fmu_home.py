"""Where a scenario's bare-named components (``fmu = "PositionPD"``) are built and found.

In this order (docs/install.md, "Where the FMUs go"):

1. ``--fmu-dir DIR`` (run, validate, campaign, info, export-ssp), else ``UAVCOSIM_FMU_DIR``;
2. a checkout keeps its own ``build/fmus``: when our component package is imported from a source
   tree (an editable install, ``pip install -e .``: its folder is the checkout's ``fmus/``, beside
   ``pyproject.toml``), that tree's ``build/fmus``, found from any folder;
3. otherwise (a wheel in site-packages) the per-user cache, ``<cache>/fmus/<key>/``
   (:mod:`uavcosim.user_cache`: ``UAVCOSIM_CACHE_DIR``, else ``~/.cache/uavcosim`` on Linux), where
   ``<key>`` hashes the installed component package's files, the pythonfmu version and the
   Python version: every install with the same components shares one folder, two versions never
   overwrite each other's FMUs, and a new version builds its own on first use.

The orchestrator never imports ``uavcosim_fmus`` (docs/architecture.md): the package is only
located (``importlib.util.find_spec`` of a top-level name imports nothing) and its files hashed.
Without it installed, bare names are looked up in ``build/fmus`` of the current folder, as before.
Each FMU also carries its own build key, so a stale one in any of these folders is rebuilt.
"""
from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
import sys
from pathlib import Path

ENV = "UAVCOSIM_FMU_DIR"
COMPONENT_PACKAGE = "uavcosim_fmus"
CHECKOUT_FMU_DIR = Path("build") / "fmus"  # relative to a checkout's top level (or, lacking our components, to the cwd)


def resolve_fmu_dir(fmu_dir: Path | str | None = None) -> Path:
    """``--fmu-dir`` if given, else ``$UAVCOSIM_FMU_DIR``, else :func:`default_fmu_dir`."""
    if fmu_dir:
        return Path(fmu_dir)
    env = os.environ.get(ENV)
    if env:
        return Path(env)
    return default_fmu_dir()


def default_fmu_dir() -> Path:
    """The folder used when neither ``--fmu-dir`` nor ``$UAVCOSIM_FMU_DIR`` names one (rules 2-3
    above); the cache's folder is created here, the checkout's by the first build."""
    package = component_package_dir()
    if package is None:
        return CHECKOUT_FMU_DIR
    checkout = checkout_of(package)
    if checkout is not None:
        return checkout / CHECKOUT_FMU_DIR
    from .user_cache import cache_subdir

    folder = cache_subdir("fmus") / components_key(package)
    folder.mkdir(exist_ok=True)
    return folder


def component_package_dir() -> Path | None:
    """The folder of the installed ``uavcosim_fmus`` package (not imported), or None."""
    spec = importlib.util.find_spec(COMPONENT_PACKAGE)
    if spec is None or not spec.origin:
        return None
    return Path(spec.origin).resolve().parent


def checkout_of(package: Path) -> Path | None:
    """The source checkout ``package`` is imported from (its ``fmus/`` folder, beside the
    project's ``pyproject.toml``), or None for an installed copy (``site-packages/uavcosim_fmus``)."""
    root = package.parent
    if package.name == "fmus" and (root / "pyproject.toml").is_file():
        return root
    return None


@functools.cache
def components_key(package: Path) -> str:
    """16 hex digits of a hash of what every FMU built from ``package`` depends on: its files
    (sources, parameters, the C loader), the pythonfmu version, the Python version."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        pythonfmu = version("pythonfmu")
    except PackageNotFoundError:
        pythonfmu = "none"
    h = hashlib.sha256(f"python={sys.version_info.major}.{sys.version_info.minor};pythonfmu={pythonfmu}\n".encode())
    for f in sorted(p for p in package.rglob("*") if p.is_file() and "__pycache__" not in p.parts):
        h.update(f"\0{f.relative_to(package).as_posix()}\0".encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]
