"""Continuous refinement of a design: configurations and forces move off the candidate grid.

The exchange algorithm picks experiments from a finite pool; this step moves each configuration
q_i inside the joint limits and each calibration force f_i inside the ball |f_i| <= force_max
with SLSQP, keeping every constraint of the problem (:mod:`robocal.constraints`) satisfied.
The criterion says how it is optimised: a criterion that is a maximum or spectral gives its
epigraph form (:meth:`robocal.criteria.Criterion.epigraph`: e.g. minimise t subject to
eta_j <= t for every test pose), a smooth one its gradient in the scaled rows B
(:meth:`~robocal.criteria.Criterion.value_and_gradient`). Both are exact in B and chained with
central finite differences of B_i in q_i (B is affine in the force, so that part is exact).
Each constraint is one SLSQP inequality block with its Jacobian in q (zero in the forces and the
epigraph variables). The refined design is kept only if its exact criterion value is lower and
every constraint holds (within ``CONSTRAINT_TOL``). A discrete load (hung weights,
:mod:`robocal.loads`) is not a variable: ``wrench_of`` recomputes each experiment's chosen load
at its moved configuration, and only q is refined.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize

from ..criteria import whiten
from ..criteria.base import Criterion, Epigraph
from ..models import IdentificationModel
from ..progress import tick
from . import refine_blocks

FD_STEP = 1e-6  # rad or m
CONSTRAINT_TOL = 1e-6
"""How far (m or rad) outside a constraint a refined pose may end (SLSQP's last iterate)."""


@dataclass(frozen=True)
class RefineResult:
    q: np.ndarray
    wrench_world: np.ndarray
    value: float
    start_value: float
    iterations: int
    accepted: bool


class _IterationCount:
    """An SLSQP callback that reports each iteration to the planner's progress
    (:func:`robocal.progress.tick`) against the cap ``maxiter``; it changes no iterate."""

    def __init__(self, maxiter: int):
        self.maxiter, self.done = int(maxiter), 0

    def __call__(self, xk) -> None:
        self.done += 1
        tick("iteration", self.done, self.maxiter, upper=True)


class _Design:
    """Evaluates scaled rows and their derivatives for variables x = [q_1, u_1, q_2, u_2, ...]
    where u_i = f_i / force_max (only for models that use a wrench and a free force; with
    ``wrench_of``, x = [q_1, q_2, ...] and the wrenches follow the configurations)."""

    def __init__(self, model: IdentificationModel, row_sigma, m: int, force_max: float,
                 wrench_of=None):
        self.model, self.row_sigma, self.m, self.F = model, row_sigma, m, force_max
        self.n = model.robot.dof
        self.wrench_of = wrench_of if model.uses_wrench else None
        self.nf = 3 if model.uses_wrench and self.wrench_of is None else 0
        self.nv = self.n + self.nf
        self.row_mask = None  # (m, rows) bool: the rows each experiment measures (tracker)

    def split(self, x):
        X = x.reshape(self.m, self.nv)
        q = X[:, : self.n]
        if self.wrench_of is not None:
            return q, self.wrench_of(q, np.arange(self.m))
        w = np.zeros((self.m, 6))
        if self.nf:
            w[:, :3] = X[:, self.n :] * self.F
        return q, w

    def rows(self, q, w):
        return self._mask(self._whitened(q, w), len(q))

    def _whitened(self, q, w):
        return whiten(self.model.rows(q, w), self.row_sigma, self.model.column_scale)

    def _mask(self, B, count: int):
        if self.row_mask is None:
            return B
        # q holds each experiment's configuration repeated count // m times, experiment-major
        return B * np.repeat(self.row_mask, count // self.m, axis=0)[:, :, None]

    def rows_and_derivatives(self, x):
        """Rows (m, r, p) at x and their derivatives (m, nv, r, p): central differences in q,
        exact in the forces. The chain is evaluated in one batch (the design's configurations,
        the shifted ones, the design's again for the unit forces) and the rows in one call, each
        row as by itself (the same numbers as alone, tests/test_kinematics.py)."""
        q, w = self.split(x)
        m, n, h = self.m, self.n, FD_STEP
        qp = np.repeat(q, 2 * n, axis=0).reshape(m, 2 * n, n)
        for k in range(n):
            qp[:, 2 * k, k] += h
            qp[:, 2 * k + 1, k] -= h
        wp = (np.repeat(w, 2 * n, axis=0) if self.wrench_of is None else
              self.wrench_of(qp.reshape(-1, n), np.repeat(np.arange(m), 2 * n)))
        qs, ws = [q, qp.reshape(-1, n)], [w, wp]
        if self.nf:  # the unit forces at the design's configurations (repeated in the batch)
            unit = np.zeros((m * 4, 6))
            for a in range(3):
                unit[a::4, a] = self.F
            qs.append(np.repeat(q, 4, axis=0))
            ws.append(unit)
        kin = self.model.kinematics(np.concatenate(qs))
        allB = whiten(self.model.rows(kin.q, np.concatenate(ws), kin=kin), self.row_sigma,
                      self.model.column_scale)
        B = self._mask(allB[:m], m)
        shape = B.shape[1:]
        Bp = self._mask(allB[m : m + 2 * n * m], 2 * n * m).reshape(m, n, 2, *shape)
        dB = [(Bp[:, :, 0] - Bp[:, :, 1]) / (2 * h)]  # (m, n, r, p)
        if self.nf:
            Bu = self._mask(allB[m + 2 * n * m :], 4 * m).reshape(m, 4, *shape)
            dB.append(Bu[:, :3] - Bu[:, 3:4])  # d B / d u_a (affine in the force)
        return B, np.concatenate(dB, axis=1)  # (m, nv, r, p)


def _pad(J: np.ndarray, extra: int) -> np.ndarray:
    """A constraint Jacobian in x with zero columns in front for the epigraph variables."""
    return np.hstack([np.zeros((J.shape[0], extra)), J])


def _ball_inequality(d: _Design):
    """``1 - |u_i|^2 >= 0``: each calibration force inside the ball |f_i| <= force_max."""
    m = d.m

    def fun(x):
        u = x.reshape(m, d.nv)[:, d.n :]
        return 1.0 - np.sum(u**2, axis=1)

    def jac(x):
        u = x.reshape(m, d.nv)[:, d.n :]
        J = np.zeros((m, m, d.nv))
        for i in range(m):
            J[i, i, d.n :] = -2 * u[i]
        return J.reshape(m, -1)

    return fun, jac


def _constraint_inequality(d: _Design, constraint):
    """A problem constraint (``values >= 0`` per configuration) as one SLSQP block: values of
    every experiment, and their block-diagonal Jacobian in q (zero in the forces)."""
    robot, m, n = d.model.robot, d.m, d.n

    def fun(x):
        q, _ = d.split(x)
        return np.asarray(constraint.values(robot, q), dtype=float).ravel()

    def jac(x):
        q, _ = d.split(x)
        Jq = np.asarray(constraint.jacobian(robot, q), dtype=float)  # (m, c, n)
        c = Jq.shape[1]
        J = np.zeros((m, c, m, d.nv))
        for i in range(m):
            J[i, :, i, :n] = Jq[i]
        return J.reshape(m * c, m * d.nv)

    return fun, jac


def refine(model: IdentificationModel, criterion: Criterion, q0, wrench0, row_sigma,
           force_max: float, max_iterations: int = 100, constraints=(), wrench_of=None,
           row_mask=None, accept=None, backtrack: int = 0, joint: bool = False) -> RefineResult:
    """Refine experiments (q0, wrench0) for ``criterion`` (bound to the test rows if it needs
    them); ``criterion.value`` decides whether the refined design is kept.

    Args:
        q0: configurations (m, n), rad or m. wrench0: calibration wrenches (m, 6), N and N·m.
        row_sigma: noise of each measurement row (m or rad).
        force_max: calibration force magnitude bound, N.
        constraints: :class:`~robocal.constraints.Constraint` objects every experiment keeps
            (a refined design that violates one by more than ``CONSTRAINT_TOL`` is not kept).
        wrench_of: for a discrete load, ``wrench_of(q, index)`` gives the wrenches of experiments
            ``index`` at configurations q (:meth:`robocal.loads.Load.wrench_of`); only q moves.
        row_mask: (m, rows) bool, the rows each experiment measures (the tracker's targets in
            sight at the start, :mod:`robocal.planning.visibility`); the others stay zero.
        accept: optional exact test ``accept(q) -> bool`` a refined design must also pass
            (the tracker's line of sight, collisions without tolerance).
        backtrack: when SLSQP's last iterate is refused (a constraint broken: switching
            closest shapes make the cell's margins non-smooth), try up to this many points
            halfway back towards the start, each inside the bounds and the force ball, and
            keep the first one that is better and passes every test.
        joint: always one SLSQP over every variable; by default designs of more than
            :data:`~robocal.planning.refine_blocks.JOINT_VARIABLES` variables (without
            ``wrench_of`` or ``row_mask``) are refined one experiment at a time
            (:mod:`robocal.planning.refine_blocks`: linear in m).
    """
    m = len(q0)
    d = _Design(model, row_sigma, m, force_max, wrench_of)
    if row_mask is not None:
        d.row_mask = np.asarray(row_mask, dtype=bool).reshape(m, -1)
    robot = model.robot
    x0 = np.concatenate([np.asarray(q0)] + ([np.asarray(wrench0)[:, :3] / force_max]
                                             if d.nf else []), axis=1).ravel()

    def exact(x):
        q, w = d.split(x)
        B = d.rows(q, w)
        B = B.reshape(-1, B.shape[-1])
        return criterion.value(B.T @ B)

    start = exact(x0)
    lo = np.concatenate([robot.lower, -np.ones(d.nf) * 1.0])
    hi = np.concatenate([robot.upper, np.ones(d.nf) * 1.0])
    bounds = list(zip(np.tile(lo, m), np.tile(hi, m)))
    cons = [_ball_inequality(d)] if d.nf else []
    cons += [_constraint_inequality(d, c) for c in constraints]
    blocks = wrench_of is None and row_mask is None and not joint
    if blocks and m * d.nv > refine_blocks.JOINT_VARIABLES:
        single = _Design(model, row_sigma, 1, force_max)
        cons1 = [_ball_inequality(single)] if single.nf else []
        cons1 += [_constraint_inequality(single, c) for c in constraints]

        def constraint_ok(qi):
            return all(bool(np.all(np.asarray(c.values(robot, qi[None])) >= -CONSTRAINT_TOL))
                       for c in constraints)

        x, nit = refine_blocks.refine_blocks(d, criterion, x0, lo, hi, cons1, exact,
                                             _minimise_epigraph, constraint_ok)
        res = scipy.optimize.OptimizeResult(x=x, nit=nit)
    elif (epigraph := criterion.epigraph(d.rows(*d.split(x0)))) is None:
        res = _minimise_smooth(d, criterion, x0, bounds, cons, max_iterations,
                               _IterationCount(max_iterations))
        x = res.x
    else:
        res = _minimise_epigraph(d, epigraph, x0, bounds, cons, max_iterations,
                                 _IterationCount(max_iterations))
        x = res.x[len(epigraph.start) :]
    # project back onto the feasible set exactly, then judge by the exact value
    X = x.reshape(m, d.nv).copy()
    X[:, : d.n] = np.clip(X[:, : d.n], robot.lower, robot.upper)
    if d.nf:
        norm = np.linalg.norm(X[:, d.n :], axis=1, keepdims=True)
        X[:, d.n :] /= np.maximum(norm, 1.0)
    x = X.ravel()

    def acceptable(x) -> tuple[bool, float]:
        value = exact(x)
        ok = bool(np.isfinite(value) and value < start)
        q, _ = d.split(x)
        if ok and constraints:  # SLSQP may end a hair outside a constraint
            ok = all(bool(np.all(np.asarray(c.values(robot, q)) >= -CONSTRAINT_TOL))
                     for c in constraints)
        if ok and accept is not None:
            ok = bool(accept(q))
        return ok, value

    accepted, value = acceptable(x)
    for _ in range(backtrack):
        if accepted:
            break
        x = x0 + 0.5 * (x - x0)  # bounds and force ball are convex: still inside
        accepted, value = acceptable(x)
    q, w = d.split(x if accepted else x0)
    if not accepted:
        value = start
    return RefineResult(q, w, float(value), float(start), int(res.nit), accepted)


def _minimise_smooth(d: _Design, criterion: Criterion, x0, bounds, cons, max_iterations: int,
                     callback=None):
    def fun(x):
        B, dB = d.rows_and_derivatives(x)
        val, gB = criterion.value_and_gradient(B)
        if not np.isfinite(val):
            return 1e300, np.zeros_like(x)
        return val, np.einsum("mrp,mvrp->mv", gB, dB).ravel()

    constraints = [{"type": "ineq", "fun": c, "jac": cj} for c, cj in cons]
    return scipy.optimize.minimize(fun, x0, jac=True, method="SLSQP", bounds=bounds,
                                   constraints=constraints, callback=callback,
                                   options={"maxiter": max_iterations, "ftol": 1e-12})


def _minimise_epigraph(d: _Design, epi: Epigraph, x0, bounds, cons, max_iterations: int,
                       callback=None):
    """Over z = [t, x]: minimise epi.objective(t) subject to coupling @ t + h(x) >= 0, then the
    ball and the problem's constraints (in that order)."""
    k = len(epi.start)
    cache = {}

    def ev(x):
        key = x.tobytes()
        if key not in cache:
            cache.clear()
            try:
                cache[key] = epi.constraint(*d.rows_and_derivatives(x))
            except np.linalg.LinAlgError:  # a trial design that identifies nothing: refused
                c = epi.coupling.shape[0]
                cache[key] = (np.full(c, -1e6), np.zeros((c, len(x))))
        return cache[key]

    def fun(z):
        val, g = epi.objective(z[:k])
        return val, np.concatenate([g, np.zeros(len(z) - k)])

    constraints = [{"type": "ineq", "fun": lambda z: epi.coupling @ z[:k] + ev(z[k:])[0],
                    "jac": lambda z: np.hstack([epi.coupling, ev(z[k:])[1]])}]
    for c, cj in cons:
        constraints.append({"type": "ineq", "fun": (lambda z, c=c: c(z[k:])),
                            "jac": (lambda z, cj=cj: _pad(cj(z[k:]), k))})
    z0 = np.concatenate([epi.start, x0])
    return scipy.optimize.minimize(fun, z0, jac=True, method="SLSQP",
                                   bounds=list(epi.bounds) + bounds, constraints=constraints,
                                   callback=callback,
                                   options={"maxiter": max_iterations, "ftol": epi.ftol})
