"""The pushing MPC's convex problem: defined once in cvxpy (DPP), solved with Clarabel.

Decision variables over a horizon of H model steps of length `dt` (s): commands u_t (px/s) and
push speeds s_t = n.u_t (an auxiliary variable tied by an equality, so that every Parameter
multiplies a Variable at most once, as DPP requires). With the contact normal n frozen over the
horizon (n = 0 when not in contact) and drifts v_r, v_c (px/s), the predictions are affine
expressions:

    p_c,t+1 = p_c,t + dt (w_c n s_t + v_c)
    p_r,t+1 = p_r,t + dt (u_t - w_r n s_t + v_r)

which is the consistent linearised push model of model.md section 7: in contact the robot
gives w_r of its normal speed and the cell takes w_c. The cost is

    q_c sum |p_c,t - r_t|^2  +  q_r sum |p_r,t - p_c,t - o_t|^2  +  r_u sum |u_t|^2
    + r_du (|u_0 - u_prev|^2 + sum |u_t - u_t-1|^2)

(r_t: the cell's reference, o_t: the robot's offset from the cell, i.e. behind it on the line
to the goal when pushing, or toward a way point round it), subject to |u_t| <= v_max (second-order
cones), s_t >= 0 (a push cannot pull) and m.(dt sum_k<=t u_k) >= b_t, the half-plane
m.p_r,t >= m.p_c0 + c that keeps an approaching robot (n = 0) off the cell, with the known terms
moved into b_t.

`ConicFastPath` solves the same problem without cvxpy in the loop: the map from parameter values
to Clarabel's data (q, A, b) is affine under DPP, so it is extracted once from cvxpy's own
canonicalisation and then applied with one small matrix product per step; Clarabel is called
directly and only its data is updated.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import NamedTuple

import clarabel
import cvxpy as cp
import numpy as np
import scipy.sparse as sp
from cvxpy.reductions.solvers.conic_solvers.clarabel_conif import dims_to_solver_cones


@dataclass(frozen=True)
class Weights:
    """Cost weights: cell tracking q_c (1/px^2), robot placement q_r (1/px^2), effort r_u and
    command change r_du ((px/s)^-2)."""

    cell: float = 1.0
    robot: float = 0.5
    effort: float = 1e-4
    smooth: float = 1e-3


class PushParams(NamedTuple):
    """The problem's parameter values, by name (px, px/s):
    p_r0, p_c0 (2,): sensed robot and cell positions; n (2,): frozen contact normal (0 off
    contact); r (H, 2): the cell's reference; o (H, 2): the robot's offset from the cell;
    m (2,), b (H,): the half-plane m.(own displacement up to t) >= b_t; u_prev (2,): the last
    command; v_r, v_c (2,): predicted drifts. r and o may be given as one (2,) row for all H."""

    p_r0: np.ndarray
    p_c0: np.ndarray
    n: np.ndarray
    r: np.ndarray
    o: np.ndarray
    m: np.ndarray
    b: np.ndarray
    u_prev: np.ndarray
    v_r: np.ndarray
    v_c: np.ndarray


class PushProblem:
    """The parametric problem (parameters: `PushParams`). `set(params)`, then `solve()` (cvxpy),
    or use a fast path."""

    PARAMS = PushParams._fields

    def __init__(self, horizon: int, dt: float, v_max: float, w_r: float, w_c: float, weights: Weights):
        H = self.horizon = int(horizon)
        self.dt, self.v_max = float(dt), float(v_max)
        P = {
            "p_r0": cp.Parameter(2, name="p_r0"), "p_c0": cp.Parameter(2, name="p_c0"),
            "n": cp.Parameter(2, name="n"), "r": cp.Parameter((H, 2), name="r"),
            "o": cp.Parameter((H, 2), name="o"), "m": cp.Parameter(2, name="m"),
            "b": cp.Parameter(H, name="b"), "u_prev": cp.Parameter(2, name="u_prev"),
            "v_r": cp.Parameter(2, name="v_r"), "v_c": cp.Parameter(2, name="v_c"),
        }
        self.params = P
        u = self.u = cp.Variable((H, 2), name="u")
        s = cp.Variable(H, name="s")
        cons = [s == u @ P["n"], s >= 0, cp.norm(u, 2, axis=1) <= self.v_max]
        pc_rows, pr_rows, moved = [], [], []
        pc_t, pr_t, moved_t = P["p_c0"], P["p_r0"], 0
        for t in range(H):
            # predictions are expressions, not variables: each Parameter multiplies a Variable once
            pc_t = pc_t + dt * (w_c * P["n"] * s[t] + P["v_c"])
            pr_t = pr_t + dt * (u[t] - w_r * P["n"] * s[t] + P["v_r"])
            moved_t = moved_t + dt * u[t]
            pc_rows.append(pc_t)
            pr_rows.append(pr_t)
            moved.append(moved_t)
        pc, pr = cp.vstack(pc_rows), cp.vstack(pr_rows)
        # the half-plane m.p_r,t >= b_t on the robot's own displacement (m.(p_r0 + drift) is folded
        # into b by the caller, as a Parameter product m.p_r0 would break DPP); it guards the
        # approach, when n = 0 and the displacement is all the robot's own
        cons.append(cp.vstack(moved) @ P["m"] >= P["b"])
        du = cp.vstack([u[0] - P["u_prev"], u[1:] - u[:-1]]) if H > 1 else u - P["u_prev"]
        cost = (
            weights.cell * cp.sum_squares(pc - P["r"])
            + weights.robot * cp.sum_squares(pr - pc - P["o"])
            + weights.effort * cp.sum_squares(u)
            + weights.smooth * cp.sum_squares(du)
        )
        self.problem = cp.Problem(cp.Minimize(cost), cons)
        self.set(PushParams(p_r0=np.zeros(2), p_c0=np.array([30.0, 0.0]), n=np.zeros(2), r=np.zeros((H, 2)),
                            o=np.zeros((H, 2)), m=np.zeros(2), b=-np.ones(H), u_prev=np.zeros(2),
                            v_r=np.zeros(2), v_c=np.zeros(2)))

    def set(self, values: PushParams) -> None:
        """Set every parameter's value."""
        for name, v in zip(self.PARAMS, values):
            param = self.params[name]
            param.value = np.array(np.broadcast_to(np.asarray(v, dtype=float), param.shape))

    def values(self) -> PushParams:
        return PushParams(*(self.params[k].value for k in self.PARAMS))

    def solve(self, **solver_opts) -> tuple[str, np.ndarray | None]:
        """Solve through cvxpy's `solve` (the reference path); returns (cvxpy status, u plan or None).

        A Clarabel failure (error or inaccurate status) returns (status, None).
        """
        try:
            self.problem.solve(solver=cp.CLARABEL, **solver_opts)
        except cp.error.SolverError as e:
            return f"error: {e}", None
        ok = self.problem.status == cp.OPTIMAL
        return self.problem.status, (self.u.value.copy() if ok else None)


class ConicFastPath:
    """Clarabel called directly on data from an affine map extracted once from cvxpy.

    Args:
        problem: the cvxpy definition (not modified apart from its parameter values).
        settings: Clarabel settings overrides, e.g. {"max_iter": 50}.
    """

    def __init__(self, problem: PushProblem, settings: dict | None = None):
        self.problem = problem
        saved = problem.values()
        sizes = [problem.params[k].size for k in PushProblem.PARAMS]
        shapes = [problem.params[k].shape for k in PushProblem.PARAMS]
        self._sizes, self._shapes = sizes, shapes
        n_theta = int(sum(sizes))

        def data_at(theta: np.ndarray):
            vals, i = [], 0
            for size, shape in zip(sizes, shapes):
                vals.append(theta[i:i + size].reshape(shape))
                i += size
            problem.set(PushParams(*vals))
            data, chain, inverse = problem.problem.get_problem_data(cp.CLARABEL)
            return data, chain, inverse

        # sample the data at 0 and at each unit vector: the map is affine in theta
        base, _, inverse = data_at(np.zeros(n_theta))
        A0 = base["A"].toarray()
        cols_A, cols_q, cols_b = [], [], []
        for j in range(n_theta):
            e = np.zeros(n_theta)
            e[j] = 1.0
            d, _, _ = data_at(e)
            cols_A.append(d["A"].toarray() - A0)
            cols_q.append(d["c"] - base["c"])
            cols_b.append(d["b"] - base["b"])
        support = (np.abs(A0) > 0) | np.any([np.abs(c) > 0 for c in cols_A], axis=0)
        rows, cols = np.nonzero(support.T)  # column-major order = CSC data order
        self._A_rows, self._A_cols = cols, rows
        self._A0 = A0[cols, rows]
        self._MA = np.stack([c[cols, rows] for c in cols_A], axis=1)
        # only the entries of A that depend on a parameter (the contact normal's and the
        # half-plane's) are recomputed and passed to Clarabel each step, as a partial update
        self._A_var = np.nonzero(np.any(self._MA != 0.0, axis=1))[0]
        self._A0_var, self._MA_var = self._A0[self._A_var], self._MA[self._A_var]
        self._q0, self._Mq = base["c"].copy(), np.stack(cols_q, axis=1)
        self._b0, self._Mb = base["b"].copy(), np.stack(cols_b, axis=1)
        self._shape_A = A0.shape
        P = base.get("P")
        self._P = sp.triu(P if P is not None else sp.csc_matrix((len(self._q0),) * 2)).tocsc()
        self._cones = dims_to_solver_cones(base["dims"])
        offsets = [inv for inv in inverse if hasattr(inv, "var_offsets")][-1]
        start = offsets.var_offsets[problem.u.id]
        self._u_slice = slice(start, start + problem.u.size)
        self._u_shape = problem.u.shape
        self.settings = clarabel.DefaultSettings()
        self.settings.verbose = False
        self.settings.presolve_enable = False
        self.settings.input_sparse_dropzeros = False
        for k, v in (settings or {}).items():
            setattr(self.settings, k, v)
        self._solver = None
        # theta is filled in place through one view per parameter (broadcasting (2,) rows)
        self._theta = np.zeros(n_theta)
        bounds = np.cumsum([0, *sizes])
        self._views = [self._theta[a:b].reshape(shape) for a, b, shape in zip(bounds[:-1], bounds[1:], shapes)]
        # Clarabel's own time, summed (for the benchmark's split): its data update and its solve
        self.update_seconds = self.solve_seconds = 0.0
        problem.set(saved)

    def set_settings(self, **settings) -> None:
        """Change Clarabel settings (e.g. max_iter); the solver is rebuilt at the next solve."""
        for k, v in settings.items():
            setattr(self.settings, k, v)
        self._solver = None

    def theta(self, values: PushParams) -> np.ndarray:
        """The parameter values as one vector (the fields of PushParams in order, row-major)."""
        for view, v in zip(self._views, values):
            view[...] = v
        return self._theta

    def solve(self, values: PushParams) -> tuple[str, np.ndarray | None]:
        """Solve for the parameter values; returns (Clarabel status, u plan or None)."""
        th = self.theta(values)
        q = self._q0 + self._Mq @ th
        b = self._b0 + self._Mb @ th
        if self._solver is None:
            a = self._A0 + self._MA @ th
            A = sp.csc_matrix((a, (self._A_rows, self._A_cols)), shape=self._shape_A)
            A.sort_indices()
            self._solver = clarabel.DefaultSolver(self._P, q, A, b, self._cones, self.settings)
        else:
            a_var = self._A0_var + self._MA_var @ th
            t0 = time.perf_counter()
            self._solver.update(q=q, A=(self._A_var, a_var), b=b)
            self.update_seconds += time.perf_counter() - t0
        t0 = time.perf_counter()
        sol = self._solver.solve()
        self.solve_seconds += time.perf_counter() - t0
        status = str(sol.status)
        if status != "Solved":
            return status, None
        x = np.asarray(sol.x)
        return status, x[self._u_slice].reshape(self._u_shape, order="F")
