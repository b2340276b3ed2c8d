"""The paper's planner (METHOD.md §4), done so that its plans are physical.

The paper plans ``q_s = K_q ÿ_d``, ``q̇_s = K_q̇ y_d⁽³⁾``, ``q̈_s = K_q̈ y_d⁽⁴⁾`` with three
constant m×m maps fitted by Levenberg–Marquardt from ``K⁰`` to the cost (22)
``Σ |Γ'(q_s, q̇_s, q̈_s) − ÿ_d|²``. Three facts decide how it is implemented here:

1. **Cost (22) is degenerate with three free maps.** ``q̇_s`` and ``q̈_s`` so defined are
   the time derivatives of ``q_s`` only if ``K_q̇ = K_q̈ = K_q`` (K is constant, so
   d/dt K_q ÿ_d = K_q y_d⁽³⁾). Left free, the maps fit the constraint with shape velocities
   and accelerations that the planned shape does not have: the optimiser's own output
   (the *internal* error) looks excellent while the shape trajectory a robot would follow,
   pushed through the dynamics (the *physical* error), misses. On a single sinusoid
   y⁽⁴⁾ = −ω² ÿ, so K_q̈ can stand in for K_q and a converged fit walks to almost no lean.
2. **With the maps tied, cost (22) still drifts.** It weighs accelerations, while what the
   paper reports (and what the robot does) is the position that eq. (18) gives after two
   integrations. A map that lowers the acceleration residual but changes the static gain
   ``K_y K`` leaves a velocity/position drift that grows over the motion (on the ballbot's
   line: 0.10 m RMS for the acceleration-optimal tied map, against 0.020 m for K⁰ itself).
3. **Directions the motion does not excite are not determined.** On the straight line
   x = y, only ``K (1, 1)ᵀ`` matters; Levenberg–Marquardt then wanders along a null space
   of the cost. A weak pull towards K⁰ (weight :data:`PRIOR_WEIGHT`, relative) fixes
   those directions and changes nothing measurable in the others.

So ``maps="tied"`` (the default) fits one map ``K = K_q = K_q̇ = K_q̈`` from K⁰ to the
*position* error of eq. (18) integrated twice from the
desired initial state, on a grid of :data:`FIT_STEP` seconds (at least :data:`MIN_FIT_NODES`
nodes; the integrand is smooth on the scale of seconds, so the result does not depend on the
output sample period), its square summed by the trapezoid rule (equal weights, ends
included, left an O(step) error that moved K with the grid: 4e-5 of the line's error between
64 and 256 nodes, against 4e-8 between 41 and 257 now), normalised by the motion's size so
that tolerances are unit-free; the dynamics' coefficients come from
Pinocchio along the current plan and are refreshed until K is a fixed point (see
:func:`_fit_tied`; with the coefficients held the problem is linear in K, so the minimiser
Levenberg–Marquardt would reach is solved for directly). Its internal and physical errors
coincide. ``maps="free"`` is the paper as written (three maps, cost (22) by Gauss–Legendre
quadrature, Levenberg–Marquardt), kept to show the degeneracy: its internal and physical
errors differ.
"""

from __future__ import annotations

from dataclasses import dataclass
import numpy as np

from ..errors import PlanningError
from ..model.output_form import (
    Linearization,
    inverse_batched,
    output_constraint,
)
from ..model.system import System
from .integration import double_integration_operator
from .inversion import remaining_error
from .trajectories import Trajectory

__all__ = ["PaperFit", "fit_paper_maps", "MAPS"]

MAPS = ("tied", "free")
_PANEL = 1.0  # quadrature panel [s]; the desired motions vary on the scale of seconds
_NODES = 4
#: Sample period [s] of the grid the tied map is fitted on, and the fewest nodes of that grid.
FIT_STEP = 0.25
MIN_FIT_NODES = 33
#: Largest number of coefficient re-evaluations, and the relative change of K that ends them.
MAX_PASSES = 10
PASS_TOL = 1e-9
#: Relative weight of the pull towards K⁰ that fixes the directions a motion does not excite.
PRIOR_WEIGHT = 1e-3


@dataclass(frozen=True)
class PaperFit:
    """Fitted maps and solver facts.

    Attributes:
        K: The maps ``(K_q, K_q̇, K_q̈)``, shape (3, m, m), in [rad per m/s^2], [rad/s per m/s^3],
            [rad/s^2 per m/s^4].
        K0: The initial guess (inverse static Jacobian), (m, m).
        maps: ``"tied"`` or ``"free"``.
        cost: Final cost: for ``"free"`` the normalised acceleration residual (mean square
            residual / mean square ÿ_d), for ``"tied"`` the sum of squares of the normalised
            position residual and the pull towards K⁰.
        iterations: For ``"tied"``: evaluations of the dynamics' coefficients with Pinocchio
            (passes of the fixed point); for ``"free"``: function evaluations of Levenberg–Marquardt.
        status: For ``"free"``: scipy's status code; for ``"tied"``: 1 when K settled as a fixed
            point, else 0. ``message`` says which.
        result: For ``"free"``: the raw ``scipy.optimize.OptimizeResult``; for ``"tied"``:
            ``None`` (each pass is one linear least-squares solve).
        nodes, coupling: For ``"tied"``: the fit's time nodes [s] (M,) and M_sx along the
            final plan there (M, m, m), from Pinocchio (reused to judge the plan).
    """

    K: np.ndarray
    K0: np.ndarray
    maps: str
    cost: float
    iterations: int
    status: int
    message: str
    success: bool
    result: object
    nodes: np.ndarray | None = None
    coupling: np.ndarray | None = None


def _solve_positive_definite(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with ``a x = b`` for the tied map's symmetric positive definite normal equations.

    They are m² × m² (at most 9 × 9), solved in numpy: scipy.linalg for them would add 0.3–0.4 s
    to the start of every plan command (``python benchmarks/integration_speed.py``, imports).

    Raises:
        PlanningError: ``a`` is not positive definite.
    """
    try:
        np.linalg.cholesky(a)
    except np.linalg.LinAlgError:
        raise PlanningError("the tied map's normal equations are not positive definite") from None
    return np.linalg.solve(a, b)


def _quadrature(duration: float) -> tuple[np.ndarray, np.ndarray]:
    panels = max(4, int(np.ceil(duration / _PANEL)))
    x, w = np.polynomial.legendre.leggauss(_NODES)
    edges = np.linspace(0.0, duration, panels + 1)
    half = 0.5 * np.diff(edges)
    mid = 0.5 * (edges[1:] + edges[:-1])
    t = (mid[:, None] + half[:, None] * x[None]).ravel()
    weights = (half[:, None] * w[None]).ravel()
    return t, weights


def _fit_tied(system: System, trajectory: Trajectory, lin: Linearization, tol: float) -> PaperFit:
    """The tied map K from K⁰ by least squares on the position error (module docstring).

    The constraint's coefficients (B, A and h_s of :mod:`shapeplan.model.output_form`)
    depend on the plan only through the small shape ``K ÿ_d``: they are evaluated with
    Pinocchio along the current plan and held while K is fitted, with gravity's dependence on
    the shape kept to first order (∂G_s/∂q_s). The held model is affine in K, so its
    least-squares problem is linear and Levenberg–Marquardt's first Gauss–Newton step from
    any start is its minimiser; that step is taken directly (one least-squares solve). The
    coefficients are then re-evaluated at the new K, until K stops changing (a fixed point,
    typically 2–3 passes, ended on the estimated change left, :func:`remaining_error`): at
    convergence the residual is the true one, from Pinocchio at every node. ``tol`` is
    unused (it is the tolerance of the free maps' solver).
    """
    m = system.n_s
    K0 = lin.K0
    grid = _tied_grid(trajectory)
    K0_size = float(np.abs(K0).max())
    prior = PRIOR_WEIGHT / K0_size
    K = K0.copy()
    passes, settled, change = 0, False, np.inf
    eye = np.eye(m * m)
    for passes in range(1, MAX_PASSES + 1):
        gram, M_sx = _tied_gram(system, lin, grid, K)
        x = _solve_positive_definite(gram[:-1, :-1] + prior**2 * eye, prior**2 * K0.ravel() - gram[:-1, -1])
        K_new = x.reshape(m, m)
        previous, change = change, float(np.abs(K_new - K).max()) / K0_size
        K = K_new
        if remaining_error(change, previous) < PASS_TOL:
            settled = True
            break
    cost = float(gram[-1, -1] + 2 * x @ gram[:-1, -1] + x @ gram[:-1, :-1] @ x + prior**2 * np.sum((x - K0.ravel()) ** 2))
    if not np.all(np.isfinite(K)):
        raise PlanningError("the tied map is not finite: the dynamics' coefficients along the plan are singular")
    return PaperFit(
        K=np.stack([K, K, K]),
        K0=K0,
        maps="tied",
        cost=cost,
        iterations=passes,
        status=1 if settled else 0,
        message=(f"K is a fixed point of the coefficient passes (estimated change left {remaining_error(change, previous):.2g}, "
                 f"{passes} passes)" if settled else f"K still changing after {passes} coefficient passes (last change {change:.2g})"),
        success=settled,
        result=None,
        nodes=grid.t,
        coupling=M_sx,
    )


@dataclass(frozen=True)
class _TiedGrid:
    """The tied map's fit grid and what the desired motion gives on it (N nodes, p outputs).

    Attributes:
        t: The nodes [s], (N,): at most :data:`FIT_STEP` apart, at least :data:`MIN_FIT_NODES`.
        node_weights: Square roots of the trapezoid weights, as a mean over the grid, divided by
            the motion's size (its largest displacement or acceleration), (N,).
        W: The double integration operator on ``t`` (accelerations to positions), (N, N).
        drift: The output's error with no acceleration at all [m], (N, p).
        rates: ÿ_d and y_d⁽³⁾ stacked, (2N, p): the shape and its rate per K.
        forcing: y_d⁽⁴⁾ and ÿ_d per node, (N, 2, p): what multiplies K in q̈_s and in gravity's
            linear part.
    """

    t: np.ndarray
    node_weights: np.ndarray
    W: np.ndarray
    drift: np.ndarray
    rates: np.ndarray
    forcing: np.ndarray


def _tied_grid(trajectory: Trajectory) -> _TiedGrid:
    """The grid the tied map is fitted on, with the desired motion's derivatives there."""
    n_fit = max(MIN_FIT_NODES, int(np.ceil(trajectory.duration / FIT_STEP)) + 1)
    t = np.linspace(0.0, trajectory.duration, n_fit)
    y, yd, ydd, y3, y4 = trajectory.derivatives(t)
    size = max(float(np.abs(y - y[0]).max()), float(np.abs(ydd).max()), 1e-9)
    # the squared position error summed by the trapezoid rule over the fit grid (as a mean over it)
    trapezoid = np.ones(n_fit)
    trapezoid[[0, -1]] = 0.5
    return _TiedGrid(
        t=t,
        node_weights=np.sqrt(trapezoid / trapezoid.sum()) / size,
        W=double_integration_operator(t),
        drift=y[0] + (t - t[0])[:, None] * yd[0] - y,
        rates=np.stack([ydd, y3]).reshape(-1, ydd.shape[1]),
        forcing=np.stack([y4, ydd], axis=1),
    )


def _tied_gram(system: System, lin: Linearization, grid: _TiedGrid, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One coefficient pass at K: the Gram matrix of the weighted ``[J, r0]`` and M_sx at the nodes.

    Returns:
        ``(gram, M_sx)``: ``gram`` (m² + 1, m² + 1), whose leading block and last column give the
        normal equations of the pass's linear least-squares problem, and M_sx along the plan of
        K, (N, m, m), from Pinocchio.
    """
    m, n_fit = system.n_s, grid.t.size
    C_s, G0 = system.C_s, lin.G0
    qs_ref, dqs_ref = (grid.rates @ K.T).reshape(2, n_fit, m)
    M_sx, M_ss, h = system.shape_coefficients(qs_ref, dqs_ref)
    h_ref = h - qs_ref @ G0.T  # gravity at the current shape, re-linearised around it
    # The held model is affine in K: a(K) = a0 + Σ_ij K_ij da_ij, so the least-squares
    # problem of the pass is linear, and Levenberg–Marquardt's first Gauss–Newton step is its
    # minimiser: solved directly. With B = M_sx C_x⁻¹ and A = M_ss − B C_s (dynamic_constraint),
    # a = −B⁻¹ (A q̈_s + h) = −F (M_ss q̈_s + h) + C_s q̈_s, F = B⁻¹ = C_x M_sx⁻¹:
    # da_ij = −(F M_ss − C_s)[:, i] (y_d⁽⁴⁾)_j − (F G0)[:, i] (ÿ_d)_j and a0 = −F h_ref.
    G0_at_nodes = np.broadcast_to(G0, (n_fit, m, m))
    FT = (system.C_x @ inverse_batched(M_sx)) @ np.concatenate([M_ss, G0_at_nodes, h_ref[:, :, None]], axis=2)
    by_forcing = FT[:, :, : 2 * m].reshape(n_fit, -1, 2, m)
    by_forcing[:, :, 0] -= C_s
    design = np.empty((n_fit, FT.shape[1], m * m + 1))  # [da_ij ..., a0] per node and output component
    design[:, :, :-1] = -(by_forcing[:, :, :, :, None] * grid.forcing[:, None, :, None, :]).sum(axis=2).reshape(
        n_fit, -1, m * m)
    design[:, :, -1] = -FT[:, :, -1]
    # residual = J x + r0 over the nodes, prior (x − vec K⁰) for the pull; normal equations
    # from one Gram matrix of [J, r0] (m² + 1 columns)
    Jr = (grid.W @ design.reshape(n_fit, -1)).reshape(design.shape)
    Jr[:, :, -1] += grid.drift
    Jr = (Jr * grid.node_weights[:, None, None]).reshape(-1, m * m + 1)
    return Jr.T @ Jr, M_sx


def fit_paper_maps(
    system: System, trajectory: Trajectory, lin: Linearization, *, maps: str = "tied", tol: float = 1e-12
) -> PaperFit:
    """Fit the paper's constant maps from K⁰ (see module docstring); ``tol`` is Levenberg–Marquardt's, for the free maps."""
    if maps not in MAPS:
        raise ValueError(f"maps must be one of {MAPS}, got {maps!r}")
    if maps == "tied":
        return _fit_tied(system, trajectory, lin, tol)
    # maps == "free": the paper as written, three maps and cost (22) by quadrature
    m = system.n_s
    K0 = lin.K0
    t, w = _quadrature(trajectory.duration)
    d = trajectory.derivatives(t)
    ydd, y3, y4 = d[2], d[3], d[4]
    mean_square = float(np.sum(w[:, None] * ydd**2) / trajectory.duration)
    if mean_square == 0.0:
        raise PlanningError("the desired output never accelerates: nothing to plan (the plan is to stay upright)")
    sqrt_w = np.sqrt(w / (trajectory.duration * mean_square))[:, None]
    x0 = np.tile(K0.ravel(), 3)

    def unpack(x):
        Kq, Kv, Ka = x.reshape(3, m, m)
        return Kq, Kv, Ka

    def residual(x):
        Kq, Kv, Ka = unpack(x)
        c = output_constraint(system, ydd @ Kq.T, y3 @ Kv.T, y4 @ Ka.T)
        return (sqrt_w * (c.output_acceleration() - ydd)).ravel()

    from scipy.optimize import least_squares  # the free maps only (0.3 s to import)

    sol = least_squares(residual, x0, method="lm", xtol=tol, ftol=tol, gtol=tol, max_nfev=200 * x0.size)
    if not np.all(np.isfinite(sol.x)):
        raise PlanningError("Levenberg–Marquardt produced non-finite maps")
    Kq, Kv, Ka = unpack(sol.x)
    return PaperFit(
        K=np.stack([Kq, Kv, Ka]),
        K0=K0,
        maps=maps,
        cost=float(np.sum(sol.fun**2)),
        iterations=int(sol.nfev),
        status=int(sol.status),
        message=str(sol.message),
        success=bool(sol.success),
        result=sol,
    )
