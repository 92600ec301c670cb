"""acausal: Modelica-style acausal component models of powertrains, compiled to fast ODEs.

    import acausal as ac
    m = ac.Model("two_mass"); ...; cm = ac.compile_model(m); res = ac.simulate(cm, t_end=1.0)

The package is layered (see docs/architecture.md): `lang` (the modelling language) <- `compiler` (the
passes and their IR) <- `simulate` (run time) <- `analysis` (linearisation, modal analysis); `inspection`
(listings, diagrams, explorer, reports) may use all of them. `api` chains the passes.
"""

import importlib.abc as _abc
import importlib.util as _util
import os as _os
import sys as _sys
from pathlib import Path as _Path


class _CheckoutFinder(_abc.MetaPathFinder):
    """`acausal.library` and `acausal.models` live in `library/` and `models/` at the repository root
    (pyproject's package-dir); an installed package maps them. When `acausal` itself is imported from a
    source checkout, this finder, first on `sys.meta_path`, maps them from the same checkout: `python -m
    pytest` at the root of a clone whose environment has an editable install of another clone (or of one
    since moved or removed) gets this clone's library and models, never the other's beside this one's core."""

    def __init__(self, package: _Path, dirs: dict):
        self.package = str(package)
        self.dirs = dirs

    def find_spec(self, name, path=None, target=None):
        d = self.dirs.get(name)
        if d is None or path is None:
            return None
        # only below this checkout's `acausal` (the parent's __path__): another copy of the package imported
        # later in the process (its modules purged) keeps its own library and models
        if not any(_os.path.realpath(p) == self.package for p in path):
            return None
        return _util.spec_from_file_location(name, d / "__init__.py", submodule_search_locations=[str(d)])


def _map_checkout():
    package = _Path(__file__).resolve().parent
    root = package.parent
    dirs = {f"{__name__}.{n}": root / n for n in ("library", "models")}
    # a checkout: pyproject.toml, library/ and models/ beside the package, none inside it (an installed
    # package holds its library and models inside)
    if (root / "pyproject.toml").is_file() and all((d / "__init__.py").is_file() for d in dirs.values()) \
            and not any((package / n).exists() for n in ("library", "models")) \
            and not any(isinstance(f, _CheckoutFinder) and f.package == str(package) for f in _sys.meta_path):
        _sys.meta_path.insert(0, _CheckoutFinder(package, dirs))


_map_checkout()

from . import inspection  # noqa: E402, F401  (registers the display hooks)
from ._version import __version__
from .analysis.linear import LinearModel, find_operating_point, linearize
from .analysis import modal  # noqa: F401  (ac.modal.compare)
from .analysis.modal import ModalAnalysis, modal_analysis
from .api import compile_model, simulate
from .compiler.compiled import CompiledModel
from .errors import (ChatteringError, ConnectError, ModelError, ParameterError, SimulationError,
                     StructurallySingularError, UnbalancedModelError)
from .lang.components import Component, Composite, Model
from .lang.connectors import Connector, HydraulicPort, Pin, RotationalFlange, TranslationalFlange
from .lang.modes import Mode, Transition
from .lang.symbolic import (Abs, Eq, Equation, Max, Min, Piecewise, acos, asin, atan, atan2, cos, cosh, der, exp,
                            if_else, log, pi, pre, sign, sin, sinh, sqrt, t, tan, tanh)
from .lang.variables import Discrete, Flow, Input, Option, Output, Parameter, Potential, Variable
from .simulate.results import OperatingPoint, SimulationResult
from .simulate.sweep import SweepResult, latin_hypercube, scatter, sobol, sweep
