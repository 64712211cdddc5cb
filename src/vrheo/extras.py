"""Optional packages: which extra brings each, and one message when it is absent.

The core of vrheo (``pip install vrheo``) needs only NumPy, Numba, SciPy,
pydantic, pymbar and tomli-w (every run folder keeps its resolved config as
TOML, which the standard library reads but cannot write). Everything else is
an extra (``pip install 'vrheo[all]'`` brings them all):

========== ============== =============================================
module     extra          used for
========== ============== =============================================
h5py       ``hdf5``       ``profiles.h5``
gsd        ``gsd``        GSD trajectories, starting from a GSD frame
pint       ``units``      the ``[units]`` table (physical units)
yaml       ``yaml``       YAML experiment files
matplotlib ``report``     ``report.html`` and its figures
rich       ``progress``   the live progress bar (plain lines without it)
pandas     ``pandas``     results and sweep tables as DataFrames
dask       ``sweep``      ``vrheo sweep`` and ``coupling.CellPool``
========== ============== =============================================
"""

from __future__ import annotations

import importlib
import importlib.util
from types import ModuleType

#: the extra that installs each optional module
EXTRA_OF = {
    "h5py": "hdf5",
    "gsd": "gsd",
    "pint": "units",
    "yaml": "yaml",
    "matplotlib": "report",
    "rich": "progress",
    "pandas": "pandas",
    "dask": "sweep",
    "distributed": "sweep",
    "pyarrow": "parquet",
    "dask_jobqueue": "cluster",
}


class MissingPackage(ImportError):
    """An optional package that a requested feature needs is not installed."""

    def __init__(self, module: str, purpose: str) -> None:
        self.module = module
        self.purpose = purpose
        super().__init__(f"{purpose} needs {module}: {install_hint(module)}")


def install_hint(module: str) -> str:
    """``pip install 'vrheo[EXTRA]'`` for ``module``."""
    return f"pip install 'vrheo[{EXTRA_OF.get(module, 'all')}]'"


def available(module: str) -> bool:
    """Whether ``module`` can be imported (without importing it)."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def require(module: str, purpose: str) -> ModuleType:
    """Import ``module``; :class:`MissingPackage` naming ``purpose`` and the
    extra to install when it is absent."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingPackage(module, purpose) from None
