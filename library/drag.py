"""Drag torques of a wet transmission (Walker thesis chapter 5): bearings, gear meshes, churning, open
wet clutches and concentric shafts, all fed by one `Oil` record.

Every element is a massless rotational element whose torque `tau` has the sign of its relative speed `w_rel`
(so the bodies it connects are slowed: flange/flange_b.tau = tau, the other side -tau, see
docs/sign_conventions.md), dissipates `loss_power = tau * w_rel >= 0`, and is smooth through w_rel = 0: where a
law has a speed-independent (Coulomb-like) part or a fractional power of |w|, the speed magnitude is replaced
by the regularised w_s = sqrt(w_rel**2 + w_small**2) and the sign by w_rel / w_s. This changes the torque by a
relative 0.5*(w_small/w_rel)**2 at |w_rel| >> w_small (5e-8 at 100 rad/s for the default 0.1 rad/s): the
solver never sees a discontinuity and the tangent damping d(tau)/d(w_rel) is finite everywhere.

Two layouts:

* flange to support (`BearingDrag`, `GearMeshFriction`, `GearChurning`, and `RoadLoad`, the vehicle's rolling
  and aerodynamic drag on the wheel axis, which has no oil parameters): `flange` on the shaft, `support`
  grounded inside unless `use_support=True`; with a connected support the element acts between the two
  (an idler gear's needle bearing between gear and shaft): w_rel = der(flange.phi - support.phi);
* between two flanges (`WetClutchDrag`, `ConcentricShaftDrag`): w_rel = der(flange_b.phi - flange_a.phi).

Oil: every element takes `oil=Oil(...)` (default `DEFAULT_OIL`) and the oil temperature `T_oil` [K]. Both are
run-time parameters (`params={"clutch_drag.T_oil": 333.15}`), so a temperature sweep does not recompile, and
one temperature moves the viscosity of every element through the same Walther (ASTM D341) law.

Linearisation: `damping_table` gives each element's equivalent viscous damping c = d(tau)/d(w_rel) at an
operating point, computed from the exact symbolic derivative of the element's own law (the same expression the
compiler sees), and `damping_by_state` one table for a list of powertrain states.

Provenance (shared/physics/dct_physics.md tags): every law here is INFERRED standard literature physics (the
thesis' chapter 5 equations and Tables 5.1/5.2 are MISSING); every default is a PLACEHOLDER for a typical DCT.
Sources are cited per element; forms marked RECALL-UNVERIFIED were written from the cited literature from memory
and must be checked against it before the numbers are trusted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import sympy

from acausal import Abs, Component, Eq, Input, Parameter, Variable, acos, der, pi, sin, sqrt
from acausal.errors import ModelError, ParameterError
from acausal.lang.functions import record_problems
from acausal.library.rotational import Flange, PartialCompliantWithRelativeStates, PartialWithSupport

#: Gravitational acceleration [m/s**2] (standard gravity), used by the churning law's Froude number.
G_STANDARD = 9.80665

_LOW_SPEED_X = 160.0   # SKF/Palmgren low-speed constant of (nu*n)**(2/3) (dct_physics.md 5.1)


# -- the oil record ------------------------------------------------------------------------------------------
def walther_constants(nu_1: float, T_1: float, nu_2: float, T_2: float) -> tuple[float, float]:
    """Constants (A, B) of log10(log10(nu + 0.7)) = A - B*log10(T) through two points (nu in mm**2/s, T in K).

    ASTM D341 (Walther) viscosity-temperature relation for petroleum liquids, valid for nu >= 2 mm**2/s.
    """
    y1 = math.log10(math.log10(nu_1 + 0.7))
    y2 = math.log10(math.log10(nu_2 + 0.7))
    B = (y1 - y2) / (math.log10(T_2) - math.log10(T_1))
    return y1 + B * math.log10(T_1), B


def walther_nu(A, B, T):
    """Kinematic viscosity [m**2/s] at T [K] from Walther constants A, B (nu in mm**2/s in the law).

    nu = 10**(10**(A - B*log10(T))) - 0.7  [mm**2/s]  (ASTM D341). Works on numbers and on sympy expressions.
    """
    if isinstance(T, sympy.Basic) or isinstance(A, sympy.Basic) or isinstance(B, sympy.Basic):
        log10_T = sympy.log(T) / sympy.log(10)
        return (10 ** (10 ** (A - B * log10_T)) - sympy.Float(0.7)) * sympy.Float(1e-6)
    return (10.0 ** (10.0 ** (A - B * math.log10(T))) - 0.7) * 1e-6


@dataclass(frozen=True)
class Oil:
    """Transmission oil: viscosity by the Walther / ASTM D341 law, density by linear thermal expansion.

    log10(log10(nu + 0.7)) = A - B*log10(T)  (nu in mm**2/s, T in K; ASTM D341, valid for nu >= 2 mm**2/s),
    with A, B through the two given points; rho(T) = rho_ref * (1 - alpha*(T - T_rho)); mu = rho * nu.

    Parameters
    ----------
    nu_1, nu_2 : float
        Kinematic viscosity [m**2/s] at T_1 and T_2 (usually 40 and 100 degC, the data-sheet values).
    T_1, T_2 : float
        Temperatures [K] of the two viscosity points (T_1 < T_2).
    rho_ref : float
        Density [kg/m**3] at T_rho.
    T_rho : float
        Reference temperature of the density [K] (default 15 degC, the data-sheet convention).
    alpha : float
        Volumetric thermal expansion coefficient [1/K] (default 6.5e-4, typical of mineral oils: INFERRED).
    name : str
        Label used in messages.
    """

    nu_1: float
    T_1: float
    nu_2: float
    T_2: float
    rho_ref: float
    T_rho: float = 288.15
    alpha: float = 6.5e-4
    name: str = "oil"

    def __post_init__(self):
        problems = record_problems(self, nonnegative=("alpha",))
        if not problems:
            if not self.T_1 < self.T_2:
                problems.append(f"T_1 = {self.T_1:g} K must be below T_2 = {self.T_2:g} K")
            elif not self.nu_1 > self.nu_2:
                problems.append(f"nu_1 = {self.nu_1:g} m**2/s must exceed nu_2 = {self.nu_2:g} m**2/s "
                                "(viscosity falls with temperature)")
            for k in ("nu_1", "nu_2"):
                if getattr(self, k) < 2e-6:
                    problems.append(f"{k} = {getattr(self, k):g} m**2/s is below 2 mm**2/s, the lower limit of "
                                    "the ASTM D341 form used here")
        if problems:
            raise ParameterError(f"Oil '{self.name}': {len(problems)} invalid value(s)", problems=problems,
                                 hint="viscosities in m**2/s, temperatures in K, e.g. Oil(nu_1=32e-6, "
                                      "T_1=313.15, nu_2=6.5e-6, T_2=373.15, rho_ref=850.0)")

    @property
    def walther_A(self) -> float:
        """Walther constant A (nu in mm**2/s, T in K)."""
        return walther_constants(self.nu_1 * 1e6, self.T_1, self.nu_2 * 1e6, self.T_2)[0]

    @property
    def walther_B(self) -> float:
        """Walther constant B (nu in mm**2/s, T in K)."""
        return walther_constants(self.nu_1 * 1e6, self.T_1, self.nu_2 * 1e6, self.T_2)[1]

    def nu(self, T: float) -> float:
        """Kinematic viscosity [m**2/s] at T [K]."""
        return walther_nu(self.walther_A, self.walther_B, T)

    def rho(self, T: float) -> float:
        """Density [kg/m**3] at T [K]."""
        return self.rho_ref * (1.0 - self.alpha * (T - self.T_rho))

    def mu(self, T: float) -> float:
        """Dynamic viscosity [Pa*s] at T [K]."""
        return self.rho(T) * self.nu(T)

    def parameters(self) -> dict:
        """The record as drag-element parameter values (oil_A, oil_B, oil_rho_ref, oil_T_rho, oil_alpha)."""
        return {"oil_A": self.walther_A, "oil_B": self.walther_B, "oil_rho_ref": float(self.rho_ref),
                "oil_T_rho": float(self.T_rho), "oil_alpha": float(self.alpha)}


#: PLACEHOLDER dual-clutch transmission fluid (INFERRED typical DCTF/ATF magnitudes, not a product's data
#: sheet): 32 mm**2/s at 40 degC, 6.5 mm**2/s at 100 degC, 850 kg/m**3 at 15 degC. At 80 degC it gives
#: about 10 mm**2/s; the hydraulics placeholder (models/params/hydraulics.py) uses 20 mm**2/s for hot ATF.
DEFAULT_OIL = Oil(nu_1=32e-6, T_1=313.15, nu_2=6.5e-6, T_2=373.15, rho_ref=850.0, name="DCTF placeholder")

#: PLACEHOLDER sump temperature [K] of a warm transmission (80 degC, INFERRED).
DEFAULT_T_OIL = 353.15
#: The oil temperatures [K] an element accepts: -40 degC (a cold start) to 160 degC. The Walther law is fitted
#: through two viscosities and extrapolated; below -40 degC it climbs past 1e4 mm**2/s towards values no
#: transmission fluid has (1e34 mm**2/s at 120 K, the number a temperature given in degC would be read as).
T_OIL_MIN, T_OIL_MAX = 233.15, 433.15


# -- the shared part of every drag element ---------------------------------------------------------------
class _Values:
    """Numeric parameter values of a component, seen through attribute access like its symbols."""

    def __init__(self, component, overrides: dict):
        self._c, self._o = component, overrides

    def __getattr__(self, name):
        v = self._o[name] if name in self._o else self._c.value(name)
        return sympy.Float(float(v))


class _OilState:
    """Viscosity and density expressions of an element at its T_oil."""

    def __init__(self, P):
        self.nu = walther_nu(P.oil_A, P.oil_B, P.T_oil)
        self.rho = P.oil_rho_ref * (1 - P.oil_alpha * (P.T_oil - P.oil_T_rho))
        self.mu = self.rho * self.nu


class PartialDragLaw(Component):
    """A drag law: tau = law(w_rel) with the sign of w_rel, loss_power = tau*w_rel, regularised at w_rel = 0.

    Subclasses implement `law(w, P, oil)` (P: parameters by attribute, oil: nu, rho, mu at T_oil or None) and
    take w_rel and tau from their layout base. `torque`, `torque_expression` and `damping` evaluate the law the
    compiler sees, with the element's parameter values.
    """

    w_small = Parameter(unit="rad/s", doc="Regularisation speed: |w_rel| becomes sqrt(w_rel**2 + w_small**2)",
                        default=0.1, min=0.0, min_exclusive=True)
    loss_power = Variable(unit="W", doc="Power dissipated (= tau*w_rel >= 0)")

    # -- build-time checks ---------------------------------------------------------------------------------
    def setup(self):
        problems = []
        for k, d in self.declarations(Parameter).items():
            v = self.value(k)
            if isinstance(v, sympy.Basic) and not v.is_number:
                continue
            why = d.violation(v)
            if why:
                problems.append(f"{self.name}.{k} {why}  ({d.doc} [{d.unit}])")
        if not problems:
            problems += self.check_geometry()
        if problems:
            raise ParameterError(f"{type(self).__name__} '{self.name}': {len(problems)} invalid parameter(s)",
                                 problems=problems, hint=self.hint())

    def check_geometry(self) -> list[str]:
        """Problems with relations between parameters (numeric values only)."""
        return []

    def hint(self) -> str:
        return f"see the {type(self).__name__} docstring for the units and the placeholder values"

    def _num(self, name):
        v = self.value(name)
        return float(v) if not isinstance(v, sympy.Basic) or v.is_number else None

    # -- the law -----------------------------------------------------------------------------------------
    def law(self, w, P, oil):
        """Drag torque [N*m] at relative speed w (same sign as w)."""
        raise NotImplementedError

    def _oil(self, P):
        return None

    def equations(self):
        tau = self.law(self.w_rel, self, self._oil(self))
        return [*super().equations(), Eq(self.tau, tau), Eq(self.loss_power, self.tau * self.w_rel)]

    def torque_expression(self, w, T_oil: float | None = None, **params):
        """The drag law as a sympy expression in `w` with this element's numeric parameter values
        (T_oil, for elements in oil, and any parameter overridable by keyword)."""
        over = dict(params)
        if T_oil is not None:
            over["T_oil"] = T_oil
        unknown = [k for k in over if k not in self.declarations(Parameter)]
        if unknown:
            raise ModelError(f"{type(self).__name__} '{self.name}' has no parameter(s) {', '.join(unknown)}",
                             hint=f"parameters: {', '.join(self.declarations(Parameter))}")
        P = _Values(self, over)
        return self.law(w, P, self._oil(P))

    def _law_arguments(self) -> list:
        """Names of the law's arguments after w: the parameters."""
        return list(self.declarations(Parameter))

    def _functions(self):
        """(tau, dtau/dw) as float functions of (w, *parameter values), from the law with symbolic parameters
        (numbers substituted into sympy would be distributed over sums and cancel; cached per class)."""
        cls = type(self)
        if "_law_functions" not in cls.__dict__:
            names = self._law_arguments()
            syms = {k: sympy.Symbol(k, positive=True) for k in names}    # parameters >= 0
            w = sympy.Symbol("w", real=True)
            P = type("P", (), syms)
            expr = self.law(w, P, self._oil(P))
            args = (w, *syms.values())
            cls._law_functions = (names, sympy.lambdify(args, expr, "math"),
                                  sympy.lambdify(args, sympy.diff(expr, w), "math"))
        return cls._law_functions

    def _evaluate(self, which: int, w_rel, T_oil, params):
        over = dict(params)
        if T_oil is not None:
            over["T_oil"] = T_oil
        names, *fns = self._functions()
        unknown = [k for k in over if k not in names]
        if unknown:
            raise ModelError(f"{type(self).__name__} '{self.name}' has no parameter(s) {', '.join(unknown)}",
                             hint=f"parameters: {', '.join(names)}")
        values = [float(over[k]) if k in over else float(self.value(k)) for k in names]
        return float(fns[which](float(w_rel), *values))

    def torque(self, w_rel: float, T_oil: float | None = None, **params) -> float:
        """Drag torque [N*m] at w_rel [rad/s] (same sign as w_rel)."""
        return self._evaluate(0, w_rel, T_oil, params)

    def damping(self, w_rel: float, T_oil: float | None = None, **params) -> float:
        """Tangent viscous damping d(tau)/d(w_rel) [N*m*s/rad] at w_rel, from the exact symbolic derivative."""
        return self._evaluate(1, w_rel, T_oil, params)


class PartialDrag(PartialDragLaw):
    """A drag law in oil: the oil parameters come from an `Oil` record (`oil=`), at the temperature T_oil."""

    T_oil = Parameter(unit="K", doc="Oil temperature in kelvin, -40..160 degC (run-time parameter; PLACEHOLDER "
                                    "default 80 degC = 353.15 K)",
                      default=DEFAULT_T_OIL, min=T_OIL_MIN, max=T_OIL_MAX)
    oil_A = Parameter(unit="1", doc="Walther constant A of the oil (set by oil=Oil(...))",
                      default=DEFAULT_OIL.walther_A)
    oil_B = Parameter(unit="1", doc="Walther constant B of the oil (set by oil=Oil(...))",
                      default=DEFAULT_OIL.walther_B)
    oil_rho_ref = Parameter(unit="kg/m**3", doc="Oil density at oil_T_rho (set by oil=Oil(...))",
                            default=DEFAULT_OIL.rho_ref, min=0.0, min_exclusive=True)
    oil_T_rho = Parameter(unit="K", doc="Reference temperature of the oil density (set by oil=Oil(...))",
                          default=DEFAULT_OIL.T_rho, min=0.0, min_exclusive=True)
    oil_alpha = Parameter(unit="1/K", doc="Thermal expansion coefficient of the oil (set by oil=Oil(...))",
                          default=DEFAULT_OIL.alpha, min=0.0)
    nu_oil = Variable(unit="m**2/s", doc="Kinematic viscosity of the oil at T_oil")
    mu_oil = Variable(unit="Pa*s", doc="Dynamic viscosity of the oil at T_oil")

    def __init__(self, name: str, *, oil: Oil | None = None, **kwargs):
        if oil is not None:
            if not isinstance(oil, Oil):
                raise ParameterError(f"{type(self).__name__} '{name}': oil must be an Oil record, got "
                                     f"{type(oil).__name__}",
                                     hint="oil=Oil(nu_1=32e-6, T_1=313.15, nu_2=6.5e-6, T_2=373.15, rho_ref=850.0)"
                                          " or leave it out for DEFAULT_OIL")
            for k, v in oil.parameters().items():
                kwargs.setdefault(k, v)
        super().__init__(name, **kwargs)

    def _oil(self, P):
        return _OilState(P)

    def equations(self):
        oil = _OilState(self)
        return [*super().equations(), Eq(self.nu_oil, oil.nu), Eq(self.mu_oil, oil.mu)]


def _speed(w, P):
    """Regularised speed magnitude sqrt(w**2 + w_small**2) [rad/s]."""
    return sqrt(w ** 2 + P.w_small ** 2)


def _relu(z):
    """max(z, 0) as (z + |z|)/2: continuous, no event (the MSL noEvent idiom); exactly 0 for z < 0."""
    return (z + Abs(z)) / 2


def _max(x, y):
    """max(x, y) = y + max(x - y, 0): exactly y when x < y (no cancellation of a large x against y)."""
    return y + _relu(x - y)


def _min(x, y):
    """min(x, y) = x - max(x - y, 0): exactly x when x < y (no cancellation of a large y against x)."""
    return x - _relu(x - y)


class PartialDragToSupport(PartialDragLaw, PartialWithSupport):
    """Drag of a flange against the housing (or, with use_support=True, against the support flange)."""

    flange = Flange(doc="Flange of the shaft (or gear) the drag acts on")
    phi_rel = Variable(unit="rad", doc="Angle of the flange relative to the support (= flange.phi - support.phi)")
    w_rel = Variable(unit="rad/s", doc="Speed of the flange relative to the support (= der(phi_rel))")
    tau = Variable(unit="N*m", doc="Drag torque (= flange.tau; the flange's body receives -tau)")

    def equations(self):
        eqs = [*super().equations(), Eq(self.phi_rel, self.flange.phi - self.phi_support()),
               Eq(self.w_rel, der(self.phi_rel)), Eq(self.flange.tau, self.tau)]
        if self.use_support:
            eqs.append(Eq(self.support.tau, -self.tau))
        return eqs


class PartialDragBetweenFlanges(PartialDragLaw, PartialCompliantWithRelativeStates):
    """Drag between two rotating flanges: tau(w_rel), w_rel = der(flange_b.phi - flange_a.phi)."""


# -- the elements ----------------------------------------------------------------------------------------
class BearingDrag(PartialDrag, PartialDragToSupport):
    """Rolling bearing drag, SKF/Palmgren: M = M0 + M1 (viscous + load).

    M0 = 1e-7 * f0 * max((nu*n)**(2/3), 160) * dm**3   [N*mm; nu in mm**2/s, n in rpm, dm in mm]
    M1 = f1 * P1 * dm                                   [N*m; P1 in N, dm in m]
    tau = (M0 + M1) * w_rel / w_s, with n = w_s * 30/pi and w_s = sqrt(w_rel**2 + w_small**2).

    The catalogue form switches to the low-speed value 160e-7*f0*dm**3 below nu*n = 2000; the max() keeps M0
    continuous and differs from the catalogue only for 2000 <= nu*n < 2024, by at most 0.8 %. Check value D10.
    Source: Palmgren / Harris, Rolling Bearing Analysis; classic SKF catalogue friction model (dct_physics.md
    section 5.1, INFERRED). f0: about 1.5-2 for deep-groove ball bearings in oil bath or mist, 2-4 for other
    types with jet or bath lubrication; f1 about 0.0007-0.001 for ball bearings (same section).
    PLACEHOLDER defaults: a deep-groove ball bearing of a DCT input shaft, dm = 45 mm (INFERRED size), f0 = 2,
    f1 = 0.0008, P1 = 1 kN (INFERRED within the ranges of section 5.1).
    """

    f0 = Parameter(unit="1", doc="Palmgren factor of the viscous moment (type and lubrication)", default=2.0,
                   min=0.0)
    f1 = Parameter(unit="1", doc="Palmgren factor of the load moment", default=0.0008, min=0.0)
    P1 = Parameter(unit="N", doc="Equivalent load of the load moment", default=1000.0, min=0.0)
    d_m = Parameter(unit="m", doc="Mean diameter (d + D)/2", default=0.045, min=0.0, min_exclusive=True)

    def law(self, w, P, oil):
        ws = _speed(w, P)
        n_rpm = ws * 30 / pi
        x = (oil.nu * 1e6 * n_rpm) ** sympy.Rational(2, 3)
        M0 = 1e-10 * P.f0 * _max(x, _LOW_SPEED_X) * (P.d_m * 1e3) ** 3          # N*m (1e-7 N*mm)
        M1 = P.f1 * P.P1 * P.d_m
        return (M0 + M1) * w / ws


def ohlendorf_loss_factor(z1: int, u: float, eps_1: float, eps_2: float, beta_b: float = 0.0) -> float:
    """Gear loss factor H_V = pi*(u + 1)/(z1*u*cos(beta_b)) * (1 - eps_a + eps_1**2 + eps_2**2), eps_a = eps_1+eps_2.

    Ohlendorf (1958), as used in ISO/TR 14179-2 for the load-dependent mesh loss P = mu_m * H_V * P_in
    (RECALL-UNVERIFIED). z1: pinion teeth; u = z2/z1 >= 1; eps_1, eps_2: addendum contact ratios of pinion and
    wheel; beta_b: base helix angle [rad].
    """
    problems = []
    if not (z1 >= 1 and u >= 1 and eps_1 > 0 and eps_2 > 0 and 0 <= beta_b < math.pi / 2):
        problems.append(f"z1 = {z1}, u = {u}, eps_1 = {eps_1}, eps_2 = {eps_2}, beta_b = {beta_b}")
    if problems:
        raise ParameterError("ohlendorf_loss_factor: invalid gear geometry", problems=problems,
                             hint="z1 >= 1 teeth, u = z2/z1 >= 1, eps_1, eps_2 > 0, 0 <= beta_b < pi/2")
    eps_a = eps_1 + eps_2
    return math.pi * (u + 1) / (z1 * u * math.cos(beta_b)) * (1 - eps_a + eps_1 ** 2 + eps_2 ** 2)


class GearMeshFriction(PartialDrag, PartialDragToSupport):
    """Gear tooth friction loss of one mesh, on the shaft of the gear at `flange`.

    tau = mu_m * H_V * T_load * w_rel / w_s, with the mean tooth friction coefficient (ISO/TR 14179-2, after
    Schlenk; RECALL-UNVERIFIED form)
        mu_m = 0.048 * (F_bt/b / (v_sum * rho_red))**0.2 * eta**-0.05 * Ra**0.25 * X_L
    in the units of the standard: F_bt = T_load/(r_w*cos(alpha_wt)) [N], b [mm], v_sum = 2*w_s*r_w*sin(alpha_wt)
    [m/s] (sum of the flank velocities at the pitch point), rho_red [mm], eta = mu_oil [mPa*s], Ra [um]; X_L is
    the lubricant factor (1 for mineral oil). The coefficient rises with load and falls with speed and viscosity
    (the trends of Benedict & Kelley, ASLE Trans. 4, 1961, quoted by Anderson & Loewenthal, NASA TP-1622, 1980:
    dct_physics.md section 5.2). H_V is the Ohlendorf gear loss factor (`ohlendorf_loss_factor`), which averages
    the sliding velocity along the path of contact. The load T_load is a parameter (the torque the gear on
    `flange` transmits through this mesh at the operating point), so the element is a speed-dependent drag.
    PLACEHOLDER defaults (INFERRED): a lightly loaded idler mesh of a DCT, T_load = 5 N*m, r_w = 35 mm,
    alpha_wt = 20 deg, b = 18 mm, rho_red = 6 mm, Ra = 0.4 um, H_V = ohlendorf_loss_factor(20, 2, 0.8, 0.8)
    = 0.160.
    """

    T_load = Parameter(unit="N*m", doc="Torque transmitted by the gear on flange through the mesh",
                       default=5.0, min=0.0)
    r_w = Parameter(unit="m", doc="Working pitch radius of the gear on flange", default=0.035, min=0.0,
                    min_exclusive=True)
    alpha_wt = Parameter(unit="rad", doc="Working transverse pressure angle", default=math.radians(20.0),
                         min=0.0, min_exclusive=True, max=math.pi / 2, max_exclusive=True)
    b = Parameter(unit="m", doc="Face width", default=0.018, min=0.0, min_exclusive=True)
    rho_red = Parameter(unit="m", doc="Reduced radius of curvature at the pitch point", default=0.006, min=0.0,
                        min_exclusive=True)
    Ra = Parameter(unit="m", doc="Arithmetic mean roughness of the flanks", default=0.4e-6, min=0.0,
                   min_exclusive=True)
    X_L = Parameter(unit="1", doc="Lubricant factor (1: mineral oil)", default=1.0, min=0.0, min_exclusive=True)
    H_V = Parameter(unit="1", doc="Gear loss factor (ohlendorf_loss_factor)",
                    default=round(ohlendorf_loss_factor(20, 2.0, 0.8, 0.8), 6), min=0.0)

    def law(self, w, P, oil):
        ws = _speed(w, P)
        F_bt = P.T_load / (P.r_w * sympy.cos(P.alpha_wt))
        v_sum = 2 * ws * P.r_w * sin(P.alpha_wt)
        mu_m = (0.048 * ((F_bt / (P.b * 1e3)) / (v_sum * P.rho_red * 1e3)) ** 0.2 * (oil.mu * 1e3) ** -0.05
                * (P.Ra * 1e6) ** 0.25 * P.X_L)
        return mu_m * P.H_V * P.T_load * w / ws


class GearMeshFrictionTransmitted(GearMeshFriction):
    """`GearMeshFriction` whose load is the torque the mesh transmits during the run, an input signal.

    T_load = sqrt((k_in * T_in)**2 + T_idle**2), tau = GearMeshFriction's law at T_load.

    T_in is a torque signal of any sign (connect it from an element whose torque is a function of the states,
    e.g. the spring behind the gear, to keep the friction out of an algebraic loop: the friction torque acts on
    the flange whose acceleration would otherwise set its own load); k_in scales it to the torque of the gear on
    `flange` (1/ratio for a torque measured on the wheel side of the mesh). T_idle > 0 is the load floor of an
    unloaded mesh (the drag behind it, the record's idle torque): a smooth max(|k_in T_in|, T_idle), which
    differs from |k_in T_in| by the relative 0.5 (T_idle / (k_in T_in))**2 (2e-4 at 50 N m over 1 N m) and keeps
    the law (tau ~ T_load**1.2) smooth through a load reversal. With k_in = 0 the element is
    `GearMeshFriction` at the constant load T_idle (both are run-time parameters). `torque` and `damping` take
    the load as the keyword T_load.
    """

    T_load = Variable(unit="N*m", doc="Load of the friction law: sqrt((k_in*T_in)**2 + T_idle**2)")
    T_in = Input(unit="N*m", doc="Torque transmitted through the mesh, any sign (scaled by k_in)")
    k_in = Parameter(unit="1", doc="Factor from T_in to the torque of the gear on flange (e.g. 1/ratio)",
                     default=1.0)
    T_idle = Parameter(unit="N*m", doc="Load floor: torque through the mesh when T_in = 0 (PLACEHOLDER 1 N m)",
                       default=1.0, min=0.0, min_exclusive=True)

    def equations(self):
        return [*super().equations(), Eq(self.T_load, sqrt((self.k_in * self.T_in) ** 2 + self.T_idle ** 2))]

    def _law_arguments(self) -> list:
        return [*self.declarations(Parameter), "T_load"]     # the load is a run-time variable here

    def _evaluate(self, which: int, w_rel, T_oil, params):
        if "T_load" not in params:
            raise ModelError(f"GearMeshFrictionTransmitted '{self.name}': the load is a run-time variable, "
                             "torque()/damping() need it", hint="pass T_load=... [N*m], e.g. e.torque(100.0, T_load=50.0)")
        return super()._evaluate(which, w_rel, T_oil, params)

    def torque_expression(self, w, T_oil: float | None = None, **params):
        if "T_load" not in params:
            raise ModelError(f"GearMeshFrictionTransmitted '{self.name}': torque_expression needs T_load=...",
                             hint="the load is a run-time variable of this element")
        over = dict(params)
        T_load = sympy.Float(float(over.pop("T_load")))
        if T_oil is not None:
            over["T_oil"] = T_oil
        P = _Values(self, over)
        P.__dict__["T_load"] = T_load
        return self.law(w, P, self._oil(P))


class GearChurning(PartialDrag, PartialDragToSupport):
    """Churning loss of a gear dipping into the oil sump (Changenet & Velex).

    tau = 0.5 * rho * w_s**2 * S_m * R_p**3 * C_m * w_rel / w_s, with the immersed area
    S_m = R_p**2 * (2*theta - sin(2*theta)) + 2*R_p*b*theta, theta = acos(1 - h/R_p), and
    C_m = 1.366 * (h/D_p)**0.45 * (V_0/D_p**3)**0.1 * Fr**-0.6 * Re**-0.21,
    Fr = w_s**2 * R_p / g, Re = w_s * R_p**2 / nu, D_p = 2*R_p.
    Source: C. Changenet, P. Velex, "A model for the prediction of churning losses in geared transmissions",
    J. Mech. Design 129 (2007) 128-133, low-speed regime (critical Reynolds number w*R_p*b/nu < 6000)
    (RECALL-UNVERIFIED: the exponents were written from memory; check them against the paper). Above the
    regime's limit, |w_rel| > 6000*nu/(R_p*b) (`regime_limit`: about 24 rad/s for the placeholder ring gear at
    80 degC), the law is extrapolated: the paper's second correlation (critical Reynolds number > 9000) is not
    implemented, so the torque at transmission speeds is an order-of-magnitude placeholder. The windage
    forms of Anderson & Loewenthal and Dawson (dct_physics.md section 5.3) lack their constants and are not used.
    PLACEHOLDER defaults (INFERRED): a final-drive ring gear, R_p = 0.10 m, b = 25 mm, immersed h = 20 mm in
    V_0 = 1.5 L of oil.
    """

    R_p = Parameter(unit="m", doc="Pitch radius", default=0.10, min=0.0, min_exclusive=True)
    b = Parameter(unit="m", doc="Face width", default=0.025, min=0.0, min_exclusive=True)
    h = Parameter(unit="m", doc="Immersion depth (from the tip to the oil level)", default=0.02, min=0.0,
                  min_exclusive=True)
    V_0 = Parameter(unit="m**3", doc="Oil volume in the sump", default=1.5e-3, min=0.0, min_exclusive=True)

    def regime_limit(self, T_oil: float | None = None) -> float:
        """Speed [rad/s] at which the critical Reynolds number w*R_p*b/nu reaches 6000 (end of the low regime)."""
        P = _Values(self, {} if T_oil is None else {"T_oil": T_oil})
        return 6000.0 * float(_OilState(P).nu) / (float(P.R_p) * float(P.b))

    def check_geometry(self):
        R, h = self._num("R_p"), self._num("h")
        if R is not None and h is not None and h > 2 * R:
            return [f"{self.name}.h = {h:g} m exceeds the pitch diameter 2*R_p = {2 * R:g} m"]
        return []

    def law(self, w, P, oil):
        ws = _speed(w, P)
        theta = acos(1 - P.h / P.R_p)
        S_m = P.R_p ** 2 * (2 * theta - sin(2 * theta)) + 2 * P.R_p * P.b * theta
        D_p = 2 * P.R_p
        Fr = ws ** 2 * P.R_p / G_STANDARD
        Re = ws * P.R_p ** 2 / oil.nu
        C_m = 1.366 * (P.h / D_p) ** 0.45 * (P.V_0 / D_p ** 3) ** 0.1 * Fr ** -0.6 * Re ** -0.21
        return oil.rho * ws * S_m * P.R_p ** 3 * C_m * w / 2


class WetClutchDrag(PartialDrag, PartialDragBetweenFlanges):
    """Drag of an open wet multi-plate clutch: Couette shear in N oil films, the film shrinking at high slip.

    tau = N * pi * mu * w_rel * (r_e**4 - r_i**4) / (2*h),   r_e**2 = r_i**2 + phi * (r_o**2 - r_i**2),
    phi = min(1, (w_c / w_s)**2),   w_c = sqrt(20 * mu * q / (pi * rho * h**3 * r_o**2)),   q = Q / N.

    phi is the wetted fraction of the friction face. Below the critical slip w_c every gap is full (phi = 1, the
    full-film law of D11). The film between a fixed and a rotating plate pumps itself outwards at
    pi*rho*w**2*h**3*r**2/(20*mu) at radius r (thin-film flow with zero pressure gradient: our derivation); above
    w_c this capacity at r_o exceeds the supplied flow q, the film ruptures from the outer radius and, by the mass
    balance, only the fraction phi = q / capacity of the face stays wetted, from r_i outwards (the effective
    wetted radius of Yuan et al., dct_physics.md section 5.4, INFERRED; surface tension and the shear of the
    air-oil mist are neglected). So the drag peaks at w_c and then falls about as 1/w_rel, as the literature
    reports. Relative drag between the plate carriers: flange_a (e.g. the drum) and flange_b (the hub).
    PLACEHOLDER defaults (INFERRED): the DCT clutch of models/params/transmission.py (torque radius 0.13 m, 4
    friction surfaces): r_o = 0.145 m, r_i = 0.115 m, N = 4 films of h = 0.2 mm (an open-pack clearance of
    0.8 mm over the 4 interfaces), cooling flow Q = 1 L/min (INFERRED: the reduced flow of an open clutch;
    wet DCTs meter the cooling flow by demand, drivelinenews.com "Wet clutch or dry clutch?", 2010, FOUND). At 80 degC
    this gives a drag peak of 2.7 N m at the critical slip 40 rad/s, inside the 1-3 N m order of magnitude of
    open wet DCT clutch drag in warm oil (INFERRED band; E2's "about 10 % of the engine torque" is met only
    in cold oil: 16 N m at 40 degC). The earlier placeholder (h = 0.1 mm, 2 L/min: the D11 gap) peaked at
    21 N m at 80 degC, an order of magnitude too high.
    """

    N = Parameter(unit="1", doc="Number of oil films (open friction interfaces)", default=4.0, min=0.0,
                  min_exclusive=True)
    r_o = Parameter(unit="m", doc="Outer radius of the friction face", default=0.145, min=0.0, min_exclusive=True)
    r_i = Parameter(unit="m", doc="Inner radius of the friction face", default=0.115, min=0.0)
    h = Parameter(unit="m", doc="Oil film thickness (gap) of each interface", default=2e-4, min=0.0,
                  min_exclusive=True)
    Q = Parameter(unit="m**3/s", doc="Cooling oil flow through the pack (split equally over the films)",
                  default=1.0e-3 / 60, min=0.0, min_exclusive=True)

    def check_geometry(self):
        ro, ri = self._num("r_o"), self._num("r_i")
        if ro is not None and ri is not None and not ri < ro:
            return [f"{self.name}.r_i = {ri:g} m must be below r_o = {ro:g} m"]
        return []

    @staticmethod
    def _w_c2(P, oil):
        return 20 * oil.mu * (P.Q / P.N) / (pi * oil.rho * P.h ** 3 * P.r_o ** 2)

    def law(self, w, P, oil):
        ws = _speed(w, P)
        phi = _min(1, self._w_c2(P, oil) / ws ** 2)
        r_e2 = P.r_i ** 2 + phi * (P.r_o ** 2 - P.r_i ** 2)
        return P.N * pi * oil.mu * w * (r_e2 ** 2 - P.r_i ** 4) / (2 * P.h)

    def critical_slip(self, T_oil: float | None = None) -> float:
        """Slip speed w_c [rad/s] above which the film no longer fills the gaps (the drag peak)."""
        P = _Values(self, {} if T_oil is None else {"T_oil": T_oil})
        return math.sqrt(float(self._w_c2(P, _OilState(P))))


class ConcentricShaftDrag(PartialDrag, PartialDragBetweenFlanges):
    """Oil shear in the annular gap between the nested input shafts of a DCT (Petroff).

    tau = 2 * pi * mu * r**3 * L * w_rel / c   (laminar Couette flow in a narrow gap c << r; check value D12).
    Source: Petroff's law (e.g. Hamrock, Fundamentals of Fluid Film Lubrication), dct_physics.md section 5.5
    (INFERRED). Relative drag between the inner shaft (flange_a) and the outer hollow shaft (flange_b).
    PLACEHOLDER defaults (INFERRED): r = 22 mm, L = 150 mm, radial clearance c = 0.5 mm.
    """

    r = Parameter(unit="m", doc="Mean radius of the gap", default=0.022, min=0.0, min_exclusive=True)
    L = Parameter(unit="m", doc="Wetted length of the gap", default=0.15, min=0.0, min_exclusive=True)
    c = Parameter(unit="m", doc="Radial clearance", default=5e-4, min=0.0, min_exclusive=True)

    def check_geometry(self):
        r, c = self._num("r"), self._num("c")
        if r is not None and c is not None and not c < r:
            return [f"{self.name}.c = {c:g} m must be well below the radius r = {r:g} m (narrow gap)"]
        return []

    def law(self, w, P, oil):
        return 2 * pi * oil.mu * P.r ** 3 * P.L * w / P.c


class RoadLoad(PartialDragToSupport):
    """Vehicle road load on the wheel axis: rolling resistance plus aerodynamic drag.

    F = m*g*C_r * w_rel/w_s + 0.5*rho_air*C_d*A*r**2 * w_rel*w_s,   tau = F*r   (vehicle speed v = w_rel*r).
    Standard longitudinal vehicle dynamics (e.g. Gillespie, Fundamentals of Vehicle Dynamics, ch. 4; INFERRED);
    check value D9 of dct_physics.md section 2.3. Not an oil drag: it has no oil parameters.
    PLACEHOLDER defaults: the public MathWorks Simscape DCT vehicle (FOUND, dct_physics.md E5 / section 6.6:
    m = 1600 kg, C_d = 0.4, A = 3 m**2, r = 0.312 m) with C_r = 0.015 and rho_air = 1.2 kg/m**3 (the D9 inputs).
    """

    m = Parameter(unit="kg", doc="Vehicle mass", default=1600.0, min=0.0, min_exclusive=True)
    r = Parameter(unit="m", doc="Tyre rolling radius", default=0.312, min=0.0, min_exclusive=True)
    C_r = Parameter(unit="1", doc="Rolling resistance coefficient", default=0.015, min=0.0)
    C_d = Parameter(unit="1", doc="Aerodynamic drag coefficient", default=0.4, min=0.0)
    A = Parameter(unit="m**2", doc="Frontal area", default=3.0, min=0.0)
    rho_air = Parameter(unit="kg/m**3", doc="Air density", default=1.2, min=0.0)
    g = Parameter(unit="m/s**2", doc="Gravitational acceleration", default=G_STANDARD, min=0.0, min_exclusive=True)

    def law(self, w, P, oil):
        ws = _speed(w, P)
        F = P.m * P.g * P.C_r * w / ws + P.rho_air * P.C_d * P.A * P.r ** 2 * w * ws / 2
        return F * P.r


# -- linearised drag (thesis 5.5.1, dct_physics.md section 5.6) -----------------------------------------------
def drag_elements(source) -> dict:
    """The drag elements of a model, composite or iterable of elements, by dotted path."""
    if isinstance(source, PartialDragLaw):
        return {source.name: source}
    if isinstance(getattr(source, "components", None), dict):        # a Model or Composite
        found = {}

        def walk(container, prefix):
            for name, comp in container.components.items():
                path = f"{prefix}{name}"
                if isinstance(comp, PartialDragLaw):
                    found[path] = comp
                if isinstance(getattr(comp, "components", None), dict):
                    walk(comp, path + ".")
        walk(source, "")
        return found
    found = {}
    for e in source:
        if not isinstance(e, PartialDragLaw):
            raise ModelError(f"damping_table: {e!r} is not a drag element of acausal.library.drag",
                             hint="pass drag elements, a Model containing them, or a dict path -> element")
        found[e.name] = e
    return found


def damping_table(elements, speeds, *, T_oil: float | None = None, params: dict | None = None,
                  t: float | None = None):
    """Equivalent viscous damping of each drag element at an operating point, as a pandas DataFrame.

    Parameters
    ----------
    elements : Model, Composite, drag element, iterable of elements or dict path -> element
        The drag elements (those of acausal.library.drag found in a model, by dotted path).
    speeds : dict or SimulationResult
        Relative speed w_rel [rad/s] of each element at the operating point, by path (every element needs one);
        or a simulation result of a model holding the elements, read at time `t`: then each element's w_rel and
        its run-time parameter values (T_oil and any other override of that run) come from the result.
    T_oil : float, optional
        Oil temperature [K] for every element in oil (default: each element's own T_oil).
    params : dict, optional
        Per-element parameter overrides at this point, path -> {parameter: value} (e.g. a mesh's T_load).
    t : float, optional
        Time [s] of the operating point when `speeds` is a simulation result.

    Returns
    -------
    pandas.DataFrame
        One row per element (index: path) with columns kind, w_rel [rad/s], T_oil [K], tau [N*m],
        loss_power [W], c_tangent = d(tau)/d(w_rel) [N*m*s/rad] (exact symbolic derivative of the element's
        law at w_rel) and c_secant = tau/w_rel [N*m*s/rad] (NaN at w_rel = 0).
    """
    import pandas as pd
    import numpy as np
    elems = elements if isinstance(elements, dict) else drag_elements(elements)
    params = {k: dict(v) for k, v in (params or {}).items()}
    if not isinstance(speeds, dict) and hasattr(speeds, "t") and hasattr(speeds, "params"):
        res = speeds
        if t is None:
            raise ModelError("damping_table: a simulation result needs the time t of the operating point",
                             hint="damping_table(model, res, t=0.5)")
        missing = [p for p in elems if f"{p}.w_rel" not in res]
        if missing:
            raise ModelError(f"damping_table: the result has no w_rel of {len(missing)} drag element(s)",
                             problems=[f"{p}.w_rel" for p in missing],
                             hint="simulate the model that holds these elements")
        speeds = {p: float(np.interp(t, res.t, res[f"{p}.w_rel"])) for p in elems}
        for p, e in elems.items():
            run = {k: res.params[f"{p}.{k}"] for k in e.declarations(Parameter) if f"{p}.{k}" in res.params}
            params[p] = {**run, **params.get(p, {})}
    missing = [p for p in elems if p not in speeds]
    extra = [p for p in list(speeds) + list(params) if p not in elems]
    if missing or extra:
        problems = [f"no speed for {p}" for p in missing] + [f"{p} is not one of the drag elements"
                                                              for p in dict.fromkeys(extra)]
        raise ModelError(f"damping_table: {len(problems)} problem(s) with the operating point",
                         problems=problems, hint=f"elements: {', '.join(elems) or 'none'}")
    rows = []
    for path, e in elems.items():
        over = dict(params.get(path, {}))
        in_oil = "T_oil" in e.declarations(Parameter)
        if T_oil is not None and in_oil:
            over["T_oil"] = T_oil
        w0 = float(speeds[path])
        T = over.pop("T_oil", None)
        tau, c = e.torque(w0, T, **over), e.damping(w0, T, **over)
        if T is not None:
            over["T_oil"] = T
        T = float(over.get("T_oil", e.value("T_oil"))) if in_oil else float("nan")
        rows.append(dict(element=path, kind=type(e).__name__, w_rel=w0, T_oil=T, tau=tau, loss_power=tau * w0,
                         c_tangent=c, c_secant=tau / w0 if w0 != 0 else float("nan")))
    cols = ["element", "kind", "w_rel", "T_oil", "tau", "loss_power", "c_tangent", "c_secant"]
    return pd.DataFrame(rows, columns=cols).set_index("element")


def damping_by_state(elements, states: dict, *, T_oil: float | None = None, params: dict | None = None):
    """`damping_table` for each powertrain state, in one DataFrame indexed by (state, element).

    `states` maps a state name to its speeds dict (element path -> w_rel [rad/s]); `params` optionally maps a
    state name to that state's per-element overrides (see `damping_table`).
    """
    import pandas as pd
    if not states:
        raise ModelError("damping_by_state: no states given", hint="states={'3rd_c1_sync2_4th': {...}, ...}")
    params = dict(params or {})
    unknown = [s for s in params if s not in states]
    if unknown:
        raise ModelError(f"damping_by_state: parameter overrides for unknown state(s) {', '.join(unknown)}",
                         hint=f"states: {', '.join(states)}")
    tables = {s: damping_table(elements, sp, T_oil=T_oil, params=params.get(s)) for s, sp in states.items()}
    return pd.concat(tables, names=["state", "element"])


__all__ = ["Oil", "DEFAULT_OIL", "DEFAULT_T_OIL", "walther_constants", "walther_nu", "PartialDragLaw",
           "PartialDrag", "PartialDragToSupport", "PartialDragBetweenFlanges", "RoadLoad", "BearingDrag",
           "GearMeshFriction", "GearMeshFrictionTransmitted", "GearChurning", "WetClutchDrag", "ConcentricShaftDrag", "ohlendorf_loss_factor",
           "G_STANDARD", "drag_elements", "damping_table", "damping_by_state"]
