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

`CondensedFastPath` solves the same problem without cvxpy in the loop. cvxpy's canonical form
keeps the predictions and the residuals as auxiliary variables (60 variables, 42 equalities for
H = 6); eliminating them by hand leaves only the 2H commands: the cost is 1/2 x'P(n)x + q'x with
P = P_0 + c(n) (G kron n n') in closed form, the constraints are the 2H rows n.u_t >= 0 and the
half-planes plus H cones. Clarabel's interior-point iterations on that are about 3x cheaper.
It solves in a turned frame (`CondensedFastPath.frame`), in which P and A are the same at every
step of a phase, so a step only hands Clarabel a new q. `tests/test_mpc.py` checks that both
paths and the turned frame define the same objective and constraints at random points, and that
their solutions agree.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import clarabel
import cvxpy as cp
import numpy as np
import scipy.sparse as sp

_SOLVED = clarabel.SolverStatus.Solved


def _unit_length(length: float) -> float:
    """A length, read as exactly 1 within rounding: the normals are unit vectors, whose computed
    length is 1 +- a few ulps, and an exact 1 keeps P and A the same from step to step."""
    return 1.0 if abs(length - 1.0) <= 1e-12 else length


@dataclass(frozen=True)
class Weights:
    """Cost weights: cell tracking q_c (1/px^2), robot placement q_r (1/px^2), effort r_u and
    command change r_du ((px/s)^-2)."""

    cell: float = 1.0
    robot: float = 0.5
    effort: float = 1e-4
    smooth: float = 1e-3


class PushParams(NamedTuple):
    """The problem's parameter values, by name (px, px/s), as arrays or as sequences of floats:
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
        self.w_r, self.w_c, self.weights = float(w_r), float(w_c), weights
        P = {
            "p_r0": cp.Parameter(2, name="p_r0"), "p_c0": cp.Parameter(2, name="p_c0"),
            "n": cp.Parameter(2, name="n"), "r": cp.Parameter((H, 2), name="r"),
            "o": cp.Parameter((H, 2), name="o"), "m": cp.Parameter(2, name="m"),
            "b": cp.Parameter(H, name="b"), "u_prev": cp.Parameter(2, name="u_prev"),
            "v_r": cp.Parameter(2, name="v_r"), "v_c": cp.Parameter(2, name="v_c"),
        }
        self.params = P
        u = self.u = cp.Variable((H, 2), name="u")
        s = self.s = cp.Variable(H, name="s")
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


class TurnedPlan:
    """A plan (H, 2) (px/s) solved in a turned frame, turned back row by row as it is read: a step
    applies its first command only, the other rows are read after a failed solve. Reads as an
    array (`np.asarray`, `copy`) where all of it is wanted.

    Args:
        x: the frame's solution, (u'_0x, u'_0y, u'_1x, ...); cs, sn: cos and sin of the turn back.
    """

    __slots__ = ("x", "cs", "sn")

    def __init__(self, x, cs: float, sn: float):
        self.x, self.cs, self.sn = x, cs, sn

    def __len__(self) -> int:
        return len(self.x) // 2

    def __getitem__(self, t: int) -> np.ndarray:
        if not isinstance(t, int):
            return np.asarray(self)[t]
        if t < 0:
            t += len(self)
        if not 0 <= t < len(self):
            raise IndexError(f"plan row {t} out of range for a plan of {len(self)} rows")
        a, b = self.x[2 * t], self.x[2 * t + 1]
        return np.array((self.cs * a - self.sn * b, self.sn * a + self.cs * b))

    def __array__(self, dtype=None, copy=None) -> np.ndarray:
        u = np.array([self[t] for t in range(len(self))])  # the rows as read
        return u if dtype is None else u.astype(dtype)

    def copy(self) -> np.ndarray:
        return np.asarray(self)


class CondensedFastPath:
    """Clarabel called directly on the condensed problem (variables: the H commands only).

    With the pushed normal n frozen, the cell's and the robot's predictions are affine in the
    commands x = (u_0, ..., u_H-1) (row-major, px/s):

        p_c = c_0 + dt w_c (L kron n n') x,    p_r - p_c = e_0 + dt (L kron (I - a n n')) x,

    (L: the lower-triangular ones, a = w_r + w_c), so the cost's Hessian is
    P_0 + c(n) (2 dt^2 L'L kron n n') with c(n) = q_c w_c^2 |n|^2 + q_r (a^2 |n|^2 - 2a), and its
    linear term two small matrix products. Each step updates the data of one solver built once.

    Args:
        problem: the definition (its horizon, dt, v_max, mobility weights and cost weights).
        settings: Clarabel settings overrides, e.g. {"max_iter": 50}.
    """

    # the direction n (or m) is turned onto in `frame`: a generic one. Along an axis, n' = (1, 0)
    # makes the push-sign row a bare bound x_2t >= 0, and at a zero-gate push (the cell to stay
    # put: u'_x = 0 with a zero multiplier, degenerate) Clarabel stopped at AlmostSolved on 44 of
    # 1,200 clover states at tolerance 1e-8; in this frame, as in the world frame, it solved all
    FRAME = (0.6, 0.8)

    def __init__(self, problem: PushProblem, settings: dict | None = None):
        H, dt = problem.horizon, problem.dt
        self.H, self.dt, self.v_max = H, dt, problem.v_max
        self.w_r, self.w_c, self.weights = problem.w_r, problem.w_c, problem.weights
        W = problem.weights
        L = np.tril(np.ones((H, H)))
        D = np.eye(H) - np.eye(H, k=-1)
        I2 = np.eye(2)
        self._Lt = np.ascontiguousarray(L.T)
        self._I2 = I2
        G = 2.0 * dt * dt * (L.T @ L)
        P0 = 2.0 * (dt * dt * W.robot * np.kron(L.T @ L, I2) + W.effort * np.eye(2 * H)
                          + W.smooth * np.kron(D.T @ D, I2))
        self._a = problem.w_r + problem.w_c
        # for `frame`: the gains of q's terms, and (t, dt (t + 1)) from the horizon's end
        self._q_gains = (2.0 * dt * W.cell * problem.w_c, 2.0 * dt * W.robot, 2.0 * dt * W.robot * self._a)
        self._steps_back = [(t, dt * (t + 1)) for t in range(H - 1, -1, -1)]
        self._steps = dt * np.arange(1, H + 1)[:, None]
        # P: the full upper triangle (every entry can be non-zero through n n'), in CSC order; its
        # data is P_0 + c(n) G[i/2, j/2] (n n')[i%2, j%2], computed on the 2H(2H+1)/2 entries only
        rows, cols = np.triu_indices(2 * H)
        order = np.lexsort((rows, cols))
        self._P_rows, self._P_cols = rows[order], cols[order]
        self._P0_data = P0[self._P_rows, self._P_cols]
        self._G_data = G[self._P_rows // 2, self._P_cols // 2]
        self._nn_index = 2 * (self._P_rows % 2) + self._P_cols % 2
        # A (5H x 2H): H rows -n.u_t <= 0, H rows -dt m.sum_k<=t u_k <= -b_t, H cones (v_max, u_t)
        pattern = np.zeros((5 * H, 2 * H), dtype=bool)
        for t in range(H):
            pattern[t, 2 * t:2 * t + 2] = True
            pattern[H + t, :2 * t + 2] = True
            pattern[2 * H + 3 * t + 1, 2 * t] = pattern[2 * H + 3 * t + 2, 2 * t + 1] = True
        a_cols, a_rows = np.nonzero(pattern.T)  # column-major = CSC data order
        self._A_rows, self._A_cols = a_rows, a_cols
        self._A_data = np.where(a_rows >= 2 * H, -1.0, 0.0)  # the cones' -I; the rest set per step
        self._A_var = np.nonzero(a_rows < 2 * H)[0]  # entries set by n and m
        # each of them is one of (-n_x, -n_y, -dt m_x, -dt m_y)
        self._A_source = 2 * (a_rows[self._A_var] >= H) + a_cols[self._A_var] % 2
        self._b = np.zeros(5 * H)
        self._b[2 * H::3] = self.v_max
        self._shape_A = pattern.shape
        self.settings = clarabel.DefaultSettings()
        self.settings.verbose = False
        self.settings.presolve_enable = False
        self.settings.input_sparse_dropzeros = False  # keep the pattern when n or m is zero
        # measured on 1,000 stress-flow states against the exact KKT optimum: refinement changes
        # the plan by < 1e-3 px/s here and costs a fifth of the solve
        self.settings.iterative_refinement_enable = False
        # no equilibration: history-free solves (see _build), and no slower on this small problem
        # (0.159 ms vs 0.167 with a fixed scaling; plans within 5.4e-3 px/s of the optimum)
        self.settings.equilibrate_enable = False
        for k, v in (settings or {}).items():
            setattr(self.settings, k, v)
        # Clarabel's own time, summed (for the benchmark's split): its data update and its solve
        self.update_seconds = self.solve_seconds = 0.0
        self._build()

    def _build(self) -> None:
        """One solver per set of non-vacuous constraint blocks, each set up on fixed data; a solve
        then only updates one. With n = 0 (off contact) the push-sign rows read 0 <= 0, and with
        m = 0 and b < 0 (no half-plane) the half-plane rows 0 <= -b: constraints every x meets,
        dropped rather than handed to the interior-point method (the same problem, a smaller
        system; 0 <= 0 has no interior and costs iterations). (Clarabel keeps the scaling it
        equilibrated the first data with through updates: with equilibration on, each solve would
        depend on the controller's history, by up to 2e-3 px/s measured, and an episode's
        numbers on the episodes before it; it is off, see __init__.)"""
        H = self.H
        z2 = np.zeros(2)
        fixed = PushParams(z2, z2, np.array((0.6, 0.8)), np.zeros((H, 2)), np.zeros((H, 2)), np.array((0.8, -0.6)),
                           -np.ones(H), z2, z2, z2)
        p_data, q, a_data, b = self.vectors(fixed)
        P = sp.csc_matrix((p_data, (self._P_rows, self._P_cols)), shape=(2 * H,) * 2)
        P.sort_indices()
        self._layouts = {}
        for sign in (False, True):
            for plane in (False, True):
                rows = np.concatenate([np.arange(H)] * sign + [np.arange(H, 2 * H)] * plane
                                      + [np.arange(2 * H, 5 * H)]).astype(int)
                renumber = np.full(5 * H, -1)
                renumber[rows] = np.arange(len(rows))
                entries = np.nonzero(renumber[self._A_rows] >= 0)[0]  # CSC order is kept
                A = sp.csc_matrix((a_data[entries], (renumber[self._A_rows[entries]], self._A_cols[entries])),
                                  shape=(len(rows), 2 * H))
                A.sort_indices()
                n_lin = H * (sign + plane)
                cones = ([clarabel.NonnegativeConeT(n_lin)] if n_lin else []) + [clarabel.SecondOrderConeT(3)] * H
                solver = clarabel.DefaultSolver(P, q, A, b[rows], cones, self.settings)
                # the last entry: the (n', m') its P and A hold (None: the build's, never a solve's)
                self._layouts[sign, plane] = [solver, entries, rows, None]

    def set_settings(self, **settings) -> None:
        """Change Clarabel settings (e.g. max_iter); the solver is rebuilt on its fixed data."""
        for k, v in settings.items():
            setattr(self.settings, k, v)
        self._build()

    def _matrix_data(self, n: tuple[float, float], m: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
        """P's upper-triangle entries and A's entries (CSC order) for a normal n and half-plane m."""
        W, a = self.weights, self._a
        nx, ny = n
        nn4 = np.array((nx * nx, nx * ny, nx * ny, ny * ny))
        n2 = nx * nx + ny * ny
        c = W.cell * self.w_c * self.w_c * n2 + W.robot * (a * a * n2 - 2.0 * a)
        p_data = self._P0_data + c * self._G_data * nn4[self._nn_index]
        a_data = self._A_data.copy()
        a_data[self._A_var] = np.array((-nx, -ny, -self.dt * m[0], -self.dt * m[1]))[self._A_source]
        return p_data, a_data

    def vectors(self, values: PushParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Clarabel's data for the parameter values in the given (world) frame: P's upper-triangle
        entries and A's entries (CSC order), q and b. The reference for `frame`, which the solve uses."""
        p_r0, p_c0, n, r, o, m, b, u_prev, v_r, v_c = (np.asarray(v, dtype=float) for v in values)
        W, dt, a = self.weights, self.dt, self._a
        n = (float(n[0]), float(n[1]))
        nn = np.outer(n, n)
        p_data, a_data = self._matrix_data(n, (float(m[0]), float(m[1])))
        cell = p_c0 + self._steps * v_c - r  # p_c - r at x = 0, (H, 2)
        robot = p_r0 - p_c0 + self._steps * (v_r - v_c) - o  # p_r - p_c - o at x = 0
        Lt = self._Lt
        q = (2.0 * dt) * (W.cell * self.w_c * (Lt @ cell) @ nn + W.robot * (Lt @ robot) @ (self._I2 - a * nn))
        q[0] -= 2.0 * W.smooth * u_prev
        return p_data, q.ravel(), a_data, self._b_with(-b)

    def frame(self, values: PushParams) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float], list, list]:
        """The problem in the frame of its constraint normal: (rotation (cos, sin), n', m', q', b'_plane).

        The cost and the cones are invariant under a rotation of the plane, so rotating every vector
        by R(-theta), theta the angle from FRAME to n (to m when n = 0), gives the same problem with
        n' = |n| FRAME: P and the push-sign rows of A then depend on |n| alone (1 in contact) and,
        off contact, the half-plane rows on |m| alone. A solve then only updates q (and b, with a
        half-plane), and the plan comes back as u_t = R(theta) x'_t. Plain floats: the whole step
        is a few hundred flops, which numpy's per-call cost would multiply.
        """
        p_r0, p_c0, n, r, o, m, b, u_prev, v_r, v_c = [v.tolist() if isinstance(v, np.ndarray) else v for v in values]
        (nx, ny), (mx, my) = n, m
        f0, f1 = self.FRAME
        n_len = _unit_length(math.hypot(nx, ny))
        if n_len > 0.0:  # turn n onto FRAME
            cs, sn = (nx * f0 + ny * f1) / n_len, (ny * f0 - nx * f1) / n_len
            n_frame = (n_len * f0, n_len * f1)
            m_frame = (cs * mx + sn * my, cs * my - sn * mx)
        else:
            m_len = _unit_length(math.hypot(mx, my))
            cs, sn = ((mx * f0 + my * f1) / m_len, (my * f0 - mx * f1) / m_len) if m_len > 0.0 else (1.0, 0.0)
            n_frame = (0.0, 0.0)
            m_frame = (m_len * f0, m_len * f1) if m_len > 0.0 else (0.0, 0.0)
        H, W = self.H, self.weights
        (prx, pry), (pcx, pcy), (vrx, vry), (vcx, vcy) = p_r0, p_c0, v_r, v_c
        rr = r if isinstance(r[0], (list, tuple)) else [r] * H
        oo = o if isinstance(o[0], (list, tuple)) else [o] * H
        # residuals at x = 0 (world frame), summed from the horizon's end: C_t = (L' cell)_t and
        # E_t = (L' robot)_t; then q'_t = 2 dt (q_c w_c n'(n'.C'_t) + q_r (E'_t - a n'(n'.E'_t)))
        # with C', E' turned into the frame
        g_cell, g_rob, g_ne = self._q_gains
        n0, n1 = n_frame
        cell_x = cell_y = rob_x = rob_y = 0.0
        q = [0.0] * (2 * H)
        dpx, dpy, dvx, dvy = prx - pcx, pry - pcy, vrx - vcx, vry - vcy
        for t, k in self._steps_back:
            (r0, r1), (o0, o1) = rr[t], oo[t]
            cell_x += pcx - r0 + k * vcx
            cell_y += pcy - r1 + k * vcy
            rob_x += dpx - o0 + k * dvx
            rob_y += dpy - o1 + k * dvy
            c0, c1 = cs * cell_x + sn * cell_y, cs * cell_y - sn * cell_x
            e0, e1 = cs * rob_x + sn * rob_y, cs * rob_y - sn * rob_x
            along = g_cell * (n0 * c0 + n1 * c1) - g_ne * (n0 * e0 + n1 * e1)
            q[2 * t] = along * n0 + g_rob * e0
            q[2 * t + 1] = along * n1 + g_rob * e1
        ux, uy = u_prev
        q[0] -= 2.0 * W.smooth * (cs * ux + sn * uy)
        q[1] -= 2.0 * W.smooth * (cs * uy - sn * ux)
        return (cs, sn), n_frame, m_frame, q, [-v for v in b]

    def data(self, values: PushParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The condensed problem, dense: (P, q, A, b) of min 1/2 x'Px + q'x subject to b - Ax in
        the cones (nonnegative 2H, then H second-order cones of dimension 3)."""
        return self._dense(*self.vectors(values))

    def frame_data(self, values: PushParams) -> tuple[tuple[float, float], np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """`data` in the solve's frame: (rotation (cos, sin), P', q', A', b'); x' = R(-theta) x."""
        rotation, n, m, q, b_plane = self.frame(values)
        p_data, a_data = self._matrix_data(n, m)
        return (rotation, *self._dense(p_data, np.array(q), a_data, self._b_with(b_plane)))

    def _b_with(self, b_plane: list) -> np.ndarray:
        """The constraints' right-hand side b (5H,) with the half-plane rows set."""
        b = self._b.copy()
        b[self.H:2 * self.H] = b_plane
        return b

    def _dense(self, p_data, q, a_data, b) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        P = sp.csc_matrix((p_data, (self._P_rows, self._P_cols)), shape=(2 * self.H,) * 2).toarray()
        P = P + np.triu(P, 1).T
        A = sp.csc_matrix((a_data, (self._A_rows, self._A_cols)), shape=self._shape_A).toarray()
        return P, q.copy(), A, b.copy()

    def solve(self, values: PushParams) -> tuple[str, TurnedPlan | None]:
        """Solve for the parameter values; returns (Clarabel status, u plan (H, 2) or None)."""
        (cs, sn), n, m, q, b_plane = self.frame(values)
        sign = n[0] != 0.0 or n[1] != 0.0
        plane = m[0] != 0.0 or m[1] != 0.0 or min(b_plane) < 0.0
        layout = self._layouts[sign, plane]
        solver, entries, rows = layout[:3]
        t0 = time.perf_counter()
        # P and A depend on n' and m' only, the same at nearly every step of a phase in this frame
        key = (n, m)
        if key != layout[3]:
            p_data, a_data = self._matrix_data(n, m)
            solver.update(P=p_data, A=a_data[entries])
            layout[3] = key
        if plane:
            solver.update(q=q, b=self._b_with(b_plane)[rows])
        else:
            solver.update(q=q)
        t1 = time.perf_counter()
        sol = solver.solve()
        t2 = time.perf_counter()
        self.update_seconds += t1 - t0
        self.solve_seconds += t2 - t1
        if sol.status != _SOLVED:
            return str(sol.status), None
        return "Solved", TurnedPlan(sol.x, cs, sn)

    def kkt_solution(self, values: PushParams, x0: np.ndarray, tol: float = 1e-10) -> np.ndarray | None:
        """The exact optimum near a solver's answer `x0` (H, 2), or None if it cannot be certified.

        Takes the constraints active at x0 (cones |u_t| = v_max, half-planes, push signs), solves
        the KKT equations on them by Newton's method, and accepts the result only if it is a KKT
        point of the whole problem (feasible, multipliers >= 0): for this strictly convex problem
        that is the optimum, to rounding. A reference for tests and the benchmark, not the loop.
        """
        P, q, A, b = self.data(values)
        H, v2 = self.H, self.v_max * self.v_max
        x = np.asarray(x0, dtype=float).ravel().copy()
        cones = [t for t in range(H) if math.hypot(x[2 * t], x[2 * t + 1]) > self.v_max * (1.0 - 1e-5)]
        rows = [i for i in range(2 * H) if A[i].any() and b[i] - A[i] @ x <= 1e-5 * (1.0 + abs(b[i]))]
        lam, nu = np.zeros(len(cones)), np.zeros(len(rows))
        for _ in range(30):
            grad, hess = P @ x + q + A[rows].T @ nu, P.copy()
            jac = np.zeros((len(cones), 2 * H))
            for k, t in enumerate(cones):
                u = x[2 * t:2 * t + 2]
                grad[2 * t:2 * t + 2] += 2.0 * lam[k] * u
                hess[2 * t:2 * t + 2, 2 * t:2 * t + 2] += 2.0 * lam[k] * np.eye(2)
                jac[k, 2 * t:2 * t + 2] = 2.0 * u
            jac = np.vstack([jac, A[rows]])
            resid = np.concatenate([grad, [x[2 * t:2 * t + 2] @ x[2 * t:2 * t + 2] - v2 for t in cones],
                                    A[rows] @ x - b[rows]])
            if np.abs(resid).max() < tol * (1.0 + np.abs(q).max()):
                break
            m = len(cones) + len(rows)
            kkt = np.block([[hess, jac.T], [jac, np.zeros((m, m))]])
            step = np.linalg.lstsq(kkt, -resid, rcond=None)[0]
            x += step[:2 * H]
            lam += step[2 * H:2 * H + len(cones)]
            nu += step[2 * H + len(cones):]
        else:
            return None
        u = x.reshape(H, 2)
        feasible = bool(np.all(A[:2 * H] @ x <= b[:2 * H] + 1e-9) and np.all(np.hypot(u[:, 0], u[:, 1]) <= self.v_max + 1e-9))
        return u if feasible and np.all(lam >= -1e-9) and np.all(nu >= -1e-9) else None
