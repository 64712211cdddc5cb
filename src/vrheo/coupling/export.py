"""Fitted models as files a continuum solver reads.

* JSON (:func:`fit_record`, :func:`write_json`): the model, every parameter
  with its standard error and unit, the fit quality and the data fitted;
* OpenFOAM (openfoam.org, version 11 and later; :func:`openfoam_files`,
  :func:`write_openfoam`): ``constant/momentumTransport`` (``simulationType
  laminar``) and ``constant/physicalProperties`` (the Newtonian part
  ``nu``). OpenFOAM's viscosities are kinematic: every ``eta`` is divided by
  the density ``rho``.

  ==================  ===============================================
  vrheo model         OpenFOAM laminar model
  ==================  ===============================================
  CarreauYasuda       ``generalisedNewtonian``, ``BirdCarreau`` (``nuInf``,
                      ``k = lam``, ``n``, ``a``; ``nu = eta_0 / rho``)
  Cross               ``generalisedNewtonian``, ``CrossPowerLaw`` (``nuInf``,
                      ``m = lam``, ``n = m``, ``tauStar 0``)
  MaxwellSpectrum     ``Maxwell`` with ``modes`` (``nuM = g_i lam_i / rho``,
                      ``lambda = lam_i``; solvent ``nu`` 0)
  Giesekus            ``Giesekus`` (``nuM = eta_p / rho``, ``lambda``,
                      ``alphaG``; ``nu = eta_s / rho``)
  ==================  ===============================================
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..io.checkpoint import atomic_write_text
from .models import CarreauYasuda, Cross, Fit, Giesekus, MaxwellSpectrum

UNITS = {"eta": "viscosity", "lam": "time", "g": "pressure", "alpha": "1"}

_HEADER = """/*----------------------------*- C++ -*------------------------------*\\
  written by vrheo from a fit ({what})
\\*--------------------------------------------------------------------*/
FoamFile
{{
    format      ascii;
    class       dictionary;
    object      {obj};
}}
// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

"""


def _unit(name: str) -> str:
    for prefix, unit in UNITS.items():
        if name.startswith(prefix):
            return unit
    return "1"


def fit_record(fit: Fit) -> dict[str, Any]:
    """The fit as plain JSON data (model, parameters, quality, data)."""
    params: dict[str, dict[str, Any]] = dict(fit.parameters())
    for k, v in params.items():
        v["unit"] = _unit(k)
    rec: dict[str, Any] = {
        "model": type(fit.model).__name__,
        "parameters": params,
        "quality": fit.quality(),
        "units": "vrheo's (the fluid's) units",
    }
    if isinstance(fit.model, MaxwellSpectrum):
        rec["relaxation_times"] = fit.model.lam.tolist()
        rec["eta_0"] = fit.model.eta_0
    else:  # held parameters too (e.g. eta_inf = 0)
        rec["model_parameters"] = {
            k: float(v)
            for k, v in vars(fit.model).items()
            if isinstance(v, int | float)
        }
    rec["data"] = {
        k: (v.tolist() if isinstance(v, np.ndarray) else v)
        for k, v in fit.data.items()
        if not isinstance(v, dict)
    }
    return rec


def write_json(fit: Fit, path: str | Path) -> Path:
    """Write :func:`fit_record` to ``path`` atomically."""
    path = Path(path)
    atomic_write_text(path, json.dumps(fit_record(fit), indent=1, default=float))
    return path


def _laminar(model: Any, rho: float) -> tuple[str, float]:
    """The ``laminar`` sub-dictionary and the Newtonian ``nu``."""
    g = "{:.9g}".format
    if isinstance(model, CarreauYasuda):
        body = (f"    model           generalisedNewtonian;\n"
                f"    viscosityModel  BirdCarreau;\n"
                f"    nuInf           {g(model.eta_inf / rho)};\n"
                f"    k               {g(model.lam)};\n"
                f"    n               {g(model.n)};\n"
                f"    a               {g(model.a)};\n")  # fmt: skip
        return body, model.eta_0 / rho
    if isinstance(model, Cross):
        body = (f"    model           generalisedNewtonian;\n"
                f"    viscosityModel  CrossPowerLaw;\n"
                f"    nuInf           {g(model.eta_inf / rho)};\n"
                f"    m               {g(model.lam)};\n"
                f"    n               {g(model.m)};\n"
                f"    tauStar         0;\n")  # fmt: skip
        return body, model.eta_0 / rho
    if isinstance(model, MaxwellSpectrum):
        modes = "".join(
            f"            {{ nuM {g(gi * li / rho)}; lambda {g(li)}; }}\n"
            for gi, li in zip(model.g, model.lam, strict=True)
            if gi > 0
        )
        body = (f"    model           Maxwell;\n    MaxwellCoeffs\n    {{\n"
                f"        modes\n        (\n{modes}        );\n    }}\n")  # fmt: skip
        return body, 0.0
    if isinstance(model, Giesekus):
        body = (f"    model           Giesekus;\n    GiesekusCoeffs\n    {{\n"
                f"        nuM             {g(model.eta_p / rho)};\n"
                f"        lambda          {g(model.lam)};\n"
                f"        alphaG          {g(model.alpha)};\n    }}\n")  # fmt: skip
        return body, model.eta_s / rho
    raise ConfigError("model", type(model).__name__, "a model of vrheo.coupling.models")


def openfoam_files(fit: Fit, rho: float) -> dict[str, str]:
    """``{relative path: text}`` of the OpenFOAM case files of the fit."""
    if not rho > 0:
        raise ConfigError("rho", rho, "a density > 0")
    name = type(fit.model).__name__
    body, nu = _laminar(fit.model, rho)
    transport = (
        _HEADER.format(what=name, obj="momentumTransport")
        + f"simulationType laminar;\n\nlaminar\n{{\n{body}}}\n"
    )
    physical = (
        _HEADER.format(what=name, obj="physicalProperties")
        + f"viscosityModel  constant;\n\nnu              {nu:.9g};\n\n"
        f"rho             {rho:.9g};\n"
    )
    return {
        "constant/momentumTransport": transport,
        "constant/physicalProperties": physical,
    }


def write_openfoam(fit: Fit, case_dir: str | Path, rho: float) -> list[Path]:
    """Write :func:`openfoam_files` under ``case_dir``; the paths written."""
    out = []
    for rel, text in openfoam_files(fit, rho).items():
        p = Path(case_dir) / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(p, text)
        out.append(p)
    return out
