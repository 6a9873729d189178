"""Platforms declared as data (paper §2.1): coordinates, kinetic energy, A(q), B(q).

Nothing here is a dynamics matrix: M(q), V_m, S(q) and the reduced model (7)–(9)
are derived from these declarations by :mod:`nnstab_sym.model.dynamics`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import sympy as sp

from .. import cache
from ..errors import PlatformError
from . import platform_laws
from .platform_checks import check_model


@dataclass(frozen=True)
class LawGain:
    """A gain that a platform's tracking law has beyond the paper's k1, k2, k3 (the tricycle's k_φ): a parameter of
    the NN tracking loop on the platform, described where the law is declared.

    Attributes
    ----------
    name : str
        Its name in the law (a symbol of that name) and in design files.
    default : float
        Its default value.
    doc : str
        Its description in the parameter tables of the reports.
    positive : bool
        Whether it must be > 0.
    unit : str
        Its SI unit ("" for a pure number).
    """
    name: str
    default: float
    doc: str
    positive: bool = False
    unit: str = ""


@dataclass(frozen=True)
class Platform:
    """A platform as data (§2.1): coordinates, velocities, inputs, kinetic energy, constraints and input map.

    The model is (1)–(2): coordinates q with velocities q̇, reduced velocities ν (n − m of them), inputs τ, the kinetic
    energy T(q, q̇), the constraint matrix A(q) (m × n, A q̇ = 0, (2)) and the input map B(q) (n × r, (1)). Either S(q)
    or ``nu_def`` (the reduced velocities as expressions of q̇) is stated: S is derived in the basis ``nu_def`` defines,
    so each ν means what it is called. Symbols must be real (``real=True`` or ``positive=True``).

    Attributes
    ----------
    name : str
        A short name (``diffdrive``), used in file and folder names.
    title : str
        A one-line description for reports.
    q : tuple of sympy.Symbol
        The n generalized coordinates (x_c, y_c, θ on the paper's base).
    qd : tuple of sympy.Symbol
        Their velocities q̇, in the same order.
    nu : tuple of sympy.Symbol
        The n − m reduced velocities ν of (4) (v_L, ω on the paper's base).
    tau : tuple of sympy.Symbol
        The r actuator inputs τ (τ_R, τ_L on the paper's base).
    kinetic_energy : sympy.Expr
        T(q, q̇), a quadratic form in q̇; M(q) is its Hessian.
    A : sympy.Matrix
        The m × n constraint matrix of (2), A(q) q̇ = 0.
    B : sympy.Matrix
        The n × r input map of (1).
    S : sympy.Matrix, optional
        A stated n × (n − m) basis of null(A) (3); None: derived.
    positive : tuple of sympy.Symbol
        Parameters the physics needs > 0 (mass, inertia, lengths).
    params : dict of sympy.Symbol to float
        The parameters' numeric defaults (SI units).
    angles : tuple of sympy.Symbol
        Coordinates that enter only through sin/cos.
    notes : str
        Remarks for the report.
    tracking_law : sympy.Matrix, optional
        A tracking law ν_c(e1, e2, e3, v_r, ω_r; k1, k2, k3, k_phi; the platform's coordinates and parameters) for
        §5's task, one entry per reduced velocity (the coordinates then start with x, y, θ; a parameter is the
        controller's nominal copy in the loop); None: the platform has none (the NN tracking loop refuses it; the
        paper's base runs the paper's own loops).
    law_gains : tuple of LawGain
        The gains of ``tracking_law`` beyond k1, k2, k3, with their defaults and descriptions (the tricycle's k_φ); a
        law that names k_phi without declaring it gets the generic k_phi of the loop.
    nu_def : sympy.Matrix, optional
        What each reduced velocity is: ν = nu_def(q, q̇), one expression per entry of ``nu``, linear in q̇ (ν = Φ(q) q̇).
        S is derived in that basis ([A; Φ] S = [0; I]) when not stated, and a stated S is checked against it (Φ S = I).
        Required when S is not stated.
    ranges : dict of sympy.Symbol to (float, float)
        The declared range [lo, hi] of some coordinates: every structural claim, the realness and rank checks hold for
        q with each such coordinate in its range, and a simulation reports when the state leaves it.
    source : str
        Where the declaration came from (a platform file's path), for messages only: not part of its content nor of its
        equality.
    paper_base : bool
        The declaration is the paper's base of Fig. 1: the paper's own closed loop runs on it, with every law
        (point stabilization, tracking, path following) and the paper's parameters of §4. Only the built-in
        ``diffdrive`` says so (a platform file cannot: its loop is the NN tracking loop of its stated law).
    """
    name: str
    title: str
    q: tuple[sp.Symbol, ...]
    qd: tuple[sp.Symbol, ...]
    nu: tuple[sp.Symbol, ...]
    tau: tuple[sp.Symbol, ...]
    kinetic_energy: sp.Expr
    A: sp.Matrix  # m x n constraint rows, A(q) qd = 0   (2)
    B: sp.Matrix  # n x r input map from actuator torques  (1)
    S: sp.Matrix | None = None  # user basis of null(A); None: derived
    positive: tuple[sp.Symbol, ...] = ()  # parameters the physics needs > 0
    params: dict[sp.Symbol, float] = field(default_factory=dict)  # numeric defaults
    angles: tuple[sp.Symbol, ...] = ()  # coordinates that enter only through sin/cos
    notes: str = ""
    #: a tracking law ν_c(e1, e2, e3, v_r, ω_r; k1, k2, k3, k_phi; the platform's coordinates and parameters) for
    #: §5's task (one entry per reduced velocity; the coordinates then start with x, y, θ; a parameter is the
    #: controller's nominal copy in the loop); None: the platform has none (the NN tracking loop refuses it)
    tracking_law: sp.Matrix | None = None
    #: the gains of ``tracking_law`` beyond k1, k2, k3 (name, default, description: parameters of the loop)
    law_gains: tuple[LawGain, ...] = ()
    #: what each reduced velocity is: ν = nu_def(q, q̇), one expression per entry of ``nu``, linear in q̇
    #: (ν = Φ(q) q̇). S is derived in that basis ([A; Φ] S = [0; I]) when not stated, and a stated S is checked
    #: against it (Φ S = I). Required when S is not stated: the names of ``nu`` are then what they say.
    nu_def: sp.Matrix | None = None
    #: the declared range [lo, hi] of some coordinates (coordinate -> (lo, hi)): every structural claim, the
    #: realness and rank checks hold for q with each such coordinate in its range (an angle with a range is no
    #: longer taken over its period), and a simulation reports when the state leaves it
    ranges: dict[sp.Symbol, tuple[float, float]] = field(default_factory=dict)
    #: where the declaration came from (a platform file's path), for messages only: not part of its content
    #: (equal declarations from two files derive once) nor of its equality
    source: str = field(default="", compare=False, metadata={"content": False})
    #: the paper's base of Fig. 1: the paper's own closed loop runs on it, with every law and the paper's
    #: parameters (§4); only the built-in diffdrive says so, a platform file cannot. Not content: it changes no
    #: derivation (the derived model of a declaration is the same either way)
    paper_base: bool = field(default=False, metadata={"content": False})

    @property
    def label(self) -> str:
        """How messages name the declaration: its file's path, else ``platform NAME``."""
        return self.source or f"platform {self.name}"

    def domain_text(self) -> str:
        """The domain the claims are stated on.

        Returns
        -------
        str
            ``every q``, or ``q with phi ∈ [-1.2, 1.2]`` (ranges in the order of q).
        """
        parts = [f"{s} ∈ [{self.ranges[s][0]:g}, {self.ranges[s][1]:g}]" for s in self.q if s in self.ranges]
        return "q with " + ", ".join(parts) if parts else "every q"

    @property
    def n(self) -> int:
        """The number n of generalized coordinates."""
        return len(self.q)

    def check(self, where: str | None = None) -> None:
        """Reject declarations that are malformed before any derivation runs (one line each).

        Refused: symbols that are strings or not declared real (the Coriolis terms would silently come out wrong), A or
        B
        not a SymPy Matrix, a velocity the kinetic energy does not contain, and shape mismatches; then the model's
        checks of
        ``nnstab_sym.model.platform_checks`` (undeclared symbols, complex or non-finite values, expressions too large to
        derive, a T that is not a quadratic form, rank(A) and a stated S).

        Parameters
        ----------
        where : str, optional
            How the messages name the declaration (a platform file's path); default ``platform NAME``.

        Raises
        ------
        PlatformError
            A ``ValueError`` naming the declaration and what is wrong.
        """
        label = where or self.label  # a platform file's messages name the file
        self._check_types(label)
        n = self.n
        if len(self.qd) != n:
            raise PlatformError(f"{label}: {len(self.qd)} velocities for {n} coordinates")
        if self.A.cols != n:
            raise PlatformError(
                f"{label}: constraint matrix A has shape {self.A.shape}, expected (m, {n})"
            )
        if self.A.rows >= n:
            raise PlatformError(f"{label}: {self.A.rows} constraints leave no motion for n = {n}")
        if self.B.rows != n or self.B.cols != len(self.tau):
            raise PlatformError(
                f"{label}: input map B has shape {self.B.shape}, expected ({n}, {len(self.tau)})"
            )
        if len(self.nu) != n - self.A.rows:
            raise PlatformError(
                f"{label}: {len(self.nu)} reduced velocities, expected n - m = {n - self.A.rows}"
            )
        for p in self.positive:
            value = self.params.get(p)
            if value is None or not value > 0:
                raise PlatformError(f"{label}: parameter {p} must be positive, got {value}")
        if self.tracking_law is not None and self.tracking_law.shape != (len(self.nu), 1):
            raise PlatformError(f"{label}: tracking_law has {self.tracking_law.rows} entries, expected "
                                f"one per reduced velocity ({len(self.nu)})")
        if self.nu_def is not None and (not isinstance(self.nu_def, sp.MatrixBase)
                                        or self.nu_def.shape != (len(self.nu), 1)):
            raise PlatformError(f"{label}: nu_def must be a sympy Matrix of {len(self.nu)} expressions "
                                "(one per reduced velocity, in q and q̇)")
        if self.S is not None and not isinstance(self.S, sp.MatrixBase):
            raise PlatformError(f"{label}: S must be a sympy Matrix, got {type(self.S).__name__}")
        if self.S is not None and self.S.shape != (n, n - self.A.rows):
            raise PlatformError(
                f"{label}: S has shape {self.S.shape}, expected ({n}, {n - self.A.rows})"
            )
        check_model(self, label)

    def _check_types(self, label: str) -> None:
        for what, group in (("coordinate", self.q), ("velocity", self.qd), ("reduced velocity", self.nu),
                            ("input", self.tau), ("parameter", tuple(self.params))):
            if not isinstance(group, tuple | list):
                raise PlatformError(f"{label}: the {what}s must be a tuple of sympy Symbols, "
                                    f"got {type(group).__name__}")
            for sym in group:
                if not isinstance(sym, sp.Symbol):
                    raise PlatformError(f"{label}: {what} {sym!r} is a {type(sym).__name__}, not a "
                                        "sympy Symbol (declare it with sympy.Symbol(name, real=True))")
                if sym.is_real is not True:
                    raise PlatformError(f"{label}: {what} {sym} is not declared real: use "
                                        f"sympy.Symbol({str(sym)!r}, real=True) (or positive=True); complex "
                                        "symbols make conjugates appear and the derived matrices wrong")
        for name in ("A", "B"):
            if not isinstance(getattr(self, name), sp.MatrixBase):
                raise PlatformError(f"{label}: {name} must be a sympy Matrix, got "
                                    f"{type(getattr(self, name)).__name__} (wrap it: sympy.Matrix(...))")
        if not isinstance(self.kinetic_energy, sp.Expr):
            raise PlatformError(f"{label}: the kinetic energy must be a sympy expression, got "
                                f"{type(self.kinetic_energy).__name__}")
        missing = [v for v in self.qd if not self.kinetic_energy.has(v)]
        if missing:
            raise PlatformError(f"{label}: velocity {missing[0]} does not appear in the kinetic energy "
                                "(M(q) would be singular)")

    def with_params(self, **values: float) -> Platform:
        """A copy with some numeric defaults replaced.

        Parameters
        ----------
        **values : float
            New values by the parameter symbol's name (SI units).

        Returns
        -------
        Platform
            The copy; this one is unchanged.

        Raises
        ------
        PlatformError
            A ``ValueError`` naming the parameter, for an unknown name or a value that is not a finite real number
            (complex, nan, inf, a string, a bool).
        """
        import math
        import numbers

        by_name = {str(s): s for s in self.params}
        unknown = sorted(set(values) - set(by_name))
        if unknown:
            raise PlatformError(f"{self.label}: unknown parameter(s) {', '.join(unknown)}")
        for k, v in values.items():
            real = not isinstance(v, bool) and (isinstance(v, numbers.Real) and not isinstance(v, sp.Basic)
                                                or isinstance(v, sp.Number) and v.is_real is True)
            if not real or not math.isfinite(float(v)):
                raise PlatformError(f"{self.label}: parameter {k}: the value {v!r} is not a finite real number")
        params = dict(self.params)
        params.update({by_name[k]: float(v) for k, v in values.items()})
        return _replace(self, params=params)


def _replace(p: Platform, **changes) -> Platform:
    from dataclasses import replace

    return replace(p, **changes)


def point_force_column(point: sp.Matrix, direction: sp.Matrix, q: tuple[sp.Symbol, ...]) -> sp.Matrix:
    """Generalized force of a unit planar force at `point`: J_P(q)^T direction."""
    return (point.jacobian(sp.Matrix(q)).T * direction).applyfunc(sp.simplify)


def _planar(name: str):
    x, y, th = sp.symbols("x_c y_c theta", real=True)
    xd, yd, thd = sp.symbols(r"\dot{x}_c \dot{y}_c \dot{\theta}", real=True)
    return (x, y, th), (xd, yd, thd)


def differential_drive() -> Platform:
    """Fig. 1: two driven wheels on an axle of half-width R, centre of mass d ahead of C."""
    (x, y, th), qd = _planar("diffdrive")
    xd, yd, thd = qd
    m, Iz, R, r = sp.symbols("m I R r", positive=True)
    d = sp.Symbol("d", real=True)
    vL, w = sp.symbols("v_L omega", real=True)
    tR, tL = sp.symbols(r"\tau_R \tau_L", real=True)
    # centre of mass G = C + d (cos th, sin th); T = m|G'|^2/2 + I th'^2/2 (I about G)
    gx, gy = xd - d * sp.sin(th) * thd, yd + d * sp.cos(th) * thd
    T = m * (gx**2 + gy**2) / 2 + Iz * thd**2 / 2
    A = sp.Matrix([[-sp.sin(th), sp.cos(th), 0]])  # (5): pure rolling, no slip
    heading = sp.Matrix([sp.cos(th), sp.sin(th)])
    right = sp.Matrix([x + R * sp.sin(th), y - R * sp.cos(th)])
    left = sp.Matrix([x - R * sp.sin(th), y + R * sp.cos(th)])
    q = (x, y, th)
    B = sp.Matrix.hstack(point_force_column(right, heading, q), point_force_column(left, heading, q)) / r
    return Platform(
        name="diffdrive",
        title="Differential-drive base of Fig. 1 (centre of mass a distance d ahead of C)",
        q=q, qd=qd, nu=(vL, w), tau=(tR, tL), kinetic_energy=T, A=A, B=B,
        nu_def=sp.Matrix([xd * sp.cos(th) + yd * sp.sin(th), thd]),  # forward speed of C, turn rate
        positive=(m, Iz, R, r),
        params={m: 10.0, Iz: 5.0, R: 0.5, r: 0.05, d: 0.0},
        angles=(th,),
        notes="Paper values (§4): m = 10 kg, I = 5 kg m², R = 0.5 m, r = 0.05 m; d = 0 is the paper's case.",
        paper_base=True,
    )


def front_wheel_steered() -> Platform:
    """§2.1's other configuration: one front wheel that both drives and steers (tricycle), with its tracking law
    (:func:`~nnstab_sym.model.platform_laws.tricycle_nu_c`) and that law's gain k_φ."""
    (x, y, th), (xd, yd, thd) = _planar("tricycle")
    phi = sp.Symbol("phi", real=True)
    phid = sp.Symbol(r"\dot{\phi}", real=True)
    m, Iz, Is, L, r = sp.symbols("m I I_s L r", positive=True)
    vf, s = sp.symbols("v_f varsigma", real=True)
    td, ts = sp.symbols(r"\tau_d \tau_s", real=True)
    q = (x, y, th, phi)
    T = m * (xd**2 + yd**2) / 2 + Iz * thd**2 / 2 + Is * phid**2 / 2
    A = sp.Matrix([
        [-sp.sin(th), sp.cos(th), 0, 0],  # rear axle: no lateral slip
        [-sp.sin(th + phi), sp.cos(th + phi), L * sp.cos(phi), 0],  # front wheel: no lateral slip
    ])
    front = sp.Matrix([x + L * sp.cos(th), y + L * sp.sin(th)])
    wheel_dir = sp.Matrix([sp.cos(th + phi), sp.sin(th + phi)])
    B = sp.Matrix.hstack(point_force_column(front, wheel_dir, q) / r, sp.Matrix([0, 0, 0, 1]))
    S = sp.Matrix([
        [sp.cos(th) * sp.cos(phi), 0],
        [sp.sin(th) * sp.cos(phi), 0],
        [sp.sin(phi) / L, 0],
        [0, 1],
    ])  # nu = (front-wheel speed, steering rate)
    return Platform(
        name="tricycle",
        title="Front-wheel driven and steered base (§2.1), rear axle midpoint as reference",
        q=q, qd=(xd, yd, thd, phid), nu=(vf, s), tau=(td, ts), kinetic_energy=T, A=A, B=B, S=S,
        positive=(m, Iz, Is, L, r),
        params={m: 10.0, Iz: 5.0, Is: 0.1, L: 0.6, r: 0.05},
        angles=(th, phi),
        notes="Illustrative values (not from the paper).",
        tracking_law=platform_laws.tricycle_nu_c(phi),  # L in it is the controller's nominal L_n
        law_gains=(LawGain("k_phi", 5.0, "tricycle law: steering-angle feedback gain k_φ", True, unit="1/s"),),
    )


def omnidirectional() -> Platform:
    """Three omni wheels at 120° (no constraint): S(q) is square, as §2.1 remarks; its tracking law is
    :func:`~nnstab_sym.model.platform_laws.omni_nu_c`."""
    (x, y, th), qd = _planar("omni")
    m, Iz, L, r = sp.symbols("m I L r", positive=True)
    vx, vy, w = sp.symbols("v_x v_y omega", real=True)
    taus = sp.symbols(r"\tau_1 \tau_2 \tau_3", real=True)
    q = (x, y, th)
    xd, yd, thd = qd
    T = m * (xd**2 + yd**2) / 2 + Iz * thd**2 / 2
    cols = []
    for k in range(3):
        a = th + 2 * sp.pi * k / 3
        wheel = sp.Matrix([x + L * sp.cos(a), y + L * sp.sin(a)])
        cols.append(point_force_column(wheel, sp.Matrix([-sp.sin(a), sp.cos(a)]), q) / r)
    S = sp.Matrix([[sp.cos(th), -sp.sin(th), 0], [sp.sin(th), sp.cos(th), 0], [0, 0, 1]])  # body velocities
    return Platform(
        name="omni",
        title="Omnidirectional base, three omni wheels at 120° (S square)",
        q=q, qd=qd, nu=(vx, vy, w), tau=taus, kinetic_energy=T, A=sp.zeros(0, 3),
        B=sp.Matrix.hstack(*cols), S=S,
        positive=(m, Iz, L, r),
        params={m: 10.0, Iz: 5.0, L: 0.3, r: 0.05},
        angles=(th,),
        notes="Illustrative values (not from the paper).",
        tracking_law=platform_laws.omni_nu_c(),
    )


#: the built-in platforms by name, the one list of them (design files, messages, the CLI, the derivations)
BUILTIN: dict[str, Callable[[], Platform]] = {
    "diffdrive": differential_drive,
    "omni": omnidirectional,
    "tricycle": front_wheel_steered,
}


def get_platform(name: str) -> Platform:
    """A built-in platform by name (a key of :data:`BUILTIN`); an unknown name is a one-line
    PlatformError."""
    try:
        factory = BUILTIN[name]
    except KeyError:
        raise PlatformError(
            f"unknown platform '{name}' (known: {', '.join(sorted(BUILTIN))})"
        ) from None
    # a built-in's declaration is its code (the cache's fingerprint): keyed by the factory (a factory put in
    # BUILTIN from elsewhere is not cached)
    own = getattr(factory, "__module__", None) == __name__
    platform = cache.memo("platforms.builtin", factory.__qualname__, factory) if own else factory()
    platform.check()
    return platform
