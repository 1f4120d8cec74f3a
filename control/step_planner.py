"""Capture-point step planner: where and when the swing foot lands after a push.

**What is solved where.** *Here*, once per step decision: the landing position of the swing
foot and the step duration, as one small QP (OSQP; qpsolvers as the reference backend) on the
linear inverted pendulum (LIP), chained when one step is not enough (the controller takes the
first step and plans again at touchdown). *The whole-body QP* (:mod:`mimetic_control.wbc`):
the joints that carry the step out (stance foot hard, swing foot a soft frame task, CoM in the
stance sole, joint, velocity and self-collision limits). *The swing trajectory*
(:mod:`mimetic_control.support`): the swing foot's path from lift-off to the planned pose
(lift, swing, descend, touchdown detection).

**The QP.** In the stance foot's frame (x forward, y' = lateral distance toward the swing
foot's own side, so one formulation serves both sides), with the capture point ``xi0`` now,
``omega = sqrt(g / h)`` and the CoP held at ``p`` in the stance sole during the step
(``cop_fraction`` of the way from the sole's centre to its point nearest ``xi0``: the ankle
strategy pushes the CoP toward the capture point), the LIP puts the capture point at
touchdown after ``T`` seconds at ``xi(T) = p + (xi0 - p) tau`` with ``tau = exp(omega T)``:
linear in ``tau`` (the exponential change of variables of step-timing adaptation), so the
timing needs no grid -- ``T`` in [t_lo, t_hi] is the bound ``exp(omega t_lo) <= tau <=
exp(omega t_hi)``. Variables ``z = (u_x, u_y', tau)``; cost::

    w_capture |xi(T) - (1 - capture_blend) u|^2 + w_nominal |u - (0, nominal_width_m)|^2
        + w_time ((tau - tau_nominal) / tau_nominal)^2

(the capture point at touchdown on the new foot, or ``capture_blend`` of the way back toward
the stance foot); constraints: the reachable region (``-reach_backward_m <= u_x <=
reach_forward_m``, ``y_min <= u_y' <= reach_outward_m``, corner cuts ``|u_x| + |u_y' -
nominal_width_m| <= reach_diagonal_m``), no crossing and no self-collision (``y_min =
max(min_width_m, sole width + min_foot_gap_m)``: the swing foot stays on its own side, its
sole at least ``min_foot_gap_m`` from the stance sole), the step-time bounds (and ``T`` at
least swing distance / ``swing_speed_mps``: re-solved with a raised bound when the first
answer is too quick for its distance). A step *captures* when its predicted capture point
lies ``capture_margin_m`` inside the double-support polygon after touchdown; otherwise the
next step is planned from there (stance and swing swapped, after ``double_support_s``), up to
``max_steps``; a plan still not captured reports ``needs_more_steps`` and the residual.
Re-planning during a swing keeps its timing (:meth:`StepPlanner.landing`): with ``tau`` fixed
the cost is isotropic in ``u``, so the optimum is the unconstrained one projected onto the
landing region (a convex polygon) -- OSQP's answer without a solver call.

Units: metres, seconds, radians; world frame x forward, y left; foot poses ``(x, y, yaw)``.
"""

from __future__ import annotations

import math
import time

import numpy as np
import osqp
import qpsolvers
import scipy.sparse as sp
from mimetic_control.config import SteppingConfig
from mimetic_control.footstep import Footstep, StepPlan, StepPlanError  # noqa: F401 - re-exported
from mimetic_control.geometry import (  # noqa: F401 - nearest_in_polygon: re-exported
    convex_hull,
    foot_corners,
    nearest_in_polygon,
    nearest_point,
    predict_capture_point,
    reach_region,
    signed_margin,
)

SIDE_SIGN = {"left": 1.0, "right": -1.0}
BACKENDS = ("osqp", "qpsolvers")
# a fixed rho-adaptation interval: the default (0) picks one from the measured setup time,
# which made the iteration count -- and a few solves hitting max_iter -- depend on the load
_OSQP_SETTINGS = {"eps_abs": 1e-6, "eps_rel": 1e-6, "max_iter": 4000, "adaptive_rho_interval": 25}
_OSQP_OK = (osqp.SolverStatus.OSQP_SOLVED.value,)
# sparsity of the upper triangle of the 3 x 3 cost matrix (CSC): every entry but (0, 1)
_P_ROWS = np.array([0, 1, 0, 1, 2])
_P_PTR = np.array([0, 1, 2, 5])
_NO_LOWER = np.full(4, -np.inf)
OTHER_SIDE = {"left": "right", "right": "left"}


def _finite(name: str, value: object, n: int) -> np.ndarray:
    a = np.asarray(value, dtype=float).reshape(-1)
    if a.shape != (n,) or not np.isfinite(a).all():
        raise StepPlanError(f"expected {n} finite numbers, got {value!r}", field=name)
    return a


class StepPlanner:
    """Plans capture steps (see the module docstring for the QP).

    Args:
        cfg: the ``stepping`` configuration.
        omega: LIP natural frequency sqrt(g / h) [1/s].
        foot_half: half length and half width of a sole [m].
        backend: "osqp" (default): one OSQP workspace set up here and updated per solve
            (the QP's sparsity never changes); "qpsolvers": every solve through
            ``qpsolvers.solve_problem(..., solver="osqp")``, the same QP and answer, but
            OSQP's setup runs again each call (1-3 ms here, against ~0.1 ms).
    """

    def __init__(self, cfg: SteppingConfig, omega: float,
                 foot_half: tuple[float, float], *, backend: str = "osqp") -> None:
        if backend not in BACKENDS:
            raise StepPlanError(f"unknown backend {backend!r}: expected osqp or qpsolvers",
                                field="backend")
        if not (math.isfinite(omega) and omega > 0):
            raise StepPlanError(f"expected omega > 0 [1/s], got {omega!r}", field="omega")
        self.backend = backend
        self.cfg = cfg
        self.omega = float(omega)
        self.foot_half = (float(foot_half[0]), float(foot_half[1]))
        self.y_min = max(cfg.min_width_m, 2.0 * self.foot_half[1] + cfg.min_foot_gap_m)
        if self.y_min > cfg.reach_outward_m:
            raise StepPlanError(
                f"no room for the swing foot: sole width + min_foot_gap_m = {self.y_min:.3f} m "
                f"exceeds reach_outward_m = {cfg.reach_outward_m} m", field="min_foot_gap_m")
        # corner cuts |x| + |y' - w| <= D as G z <= h (fixed rows; z = (ux, uy', tau))
        self._G = sp.csc_matrix(np.array([[1.0, 1.0, 0.0], [1.0, -1.0, 0.0],
                                          [-1.0, 1.0, 0.0], [-1.0, -1.0, 0.0]]))
        w, dg = cfg.nominal_width_m, cfg.reach_diagonal_m
        self._h = np.array([dg + w, dg - w, dg + w, dg - w])
        try:  # the landing region of u (re-planning in closed form, :meth:`landing`)
            self._reach = reach_region(self._G.toarray()[:, :2], self._h, (
                -cfg.reach_backward_m, cfg.reach_forward_m, self.y_min, cfg.reach_outward_m))
        except ValueError as exc:
            raise StepPlanError(f"no landing region: {exc}", field="reach_diagonal_m") from exc
        self._ws = osqp.OSQP()
        A = sp.vstack([self._G, sp.eye(3)], format="csc")
        # set up once with a typical cost (OSQP scales the problem from it); the sparsity
        # pattern stays, every solve updates the values
        px, q = self._cost(np.zeros(2), np.array([0.05, 0.02]), np.array([0.0, 0.1]), 3.0)
        self._ws.setup(sp.csc_matrix((px, _P_ROWS, _P_PTR), shape=(3, 3)), q, A,
                       np.concatenate((_NO_LOWER, np.zeros(3))),
                       np.concatenate((self._h, np.ones(3))), verbose=False, **_OSQP_SETTINGS)
        # osqp >= 1: its compiled solver directly (the wrapper's update and solve add ~50 us of
        # Python per call); the same C calls and answer. Other versions: the public API.
        slv = getattr(self._ws, "_solver", None)
        self._direct = slv if all(hasattr(slv, a) for a in (
            "update_data_vec", "update_data_mat", "solve", "info", "solution")) else None
        # what the wrapper's update would clip the bounds to (+-OSQP_INFTY)
        self._l_rows = _NO_LOWER if self._direct is None else np.maximum(
            _NO_LOWER, -float(self._ws.constant("OSQP_INFTY")))
        self.last_solve_s = 0.0
        f = cfg.cop_fraction
        self._grow = f + (1.0 - f) * math.exp(self.omega * cfg.predict_s)

    # ------------------------------------------------------------------ geometry
    def sole(self, pose: np.ndarray) -> np.ndarray:
        """CCW sole polygon (4, 2) [m] of a foot pose (x, y, yaw)."""
        return foot_corners(pose[:2], float(pose[2]), *self.foot_half)

    def double_polygon(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """CCW hull (N, 2) [m] of two soles at poses (x, y, yaw)."""
        return convex_hull(np.vstack([self.sole(a), self.sole(b)]))

    def predicted_margin(self, x: float, y: float, polygon: np.ndarray) -> float:
        """Signed margin [m] in ``polygon`` (N, 2) (CCW) of the capture point (x, y) [m]
        predicted ``predict_s`` ahead (:func:`predict_capture_point`; plain floats when the
        point is inside, the common case: this runs every control tick)."""
        m = signed_margin((x, y), polygon)
        if m < 0.0:
            pred = predict_capture_point(np.array([x, y]), polygon, self.omega,
                                         self.cfg.predict_s, self.cfg.cop_fraction)
            return signed_margin(pred, polygon)
        n = len(polygon)
        cx = sum(float(p[0]) for p in polygon) / n
        cy = sum(float(p[1]) for p in polygon) / n
        # inside: the CoP is cop_fraction of the way from the centroid to the point itself
        g = self._grow
        return signed_margin((cx + (x - cx) * g, cy + (y - cy) * g), polygon)

    def landing(self, capture_point: np.ndarray, stance: str, stance_pose: np.ndarray,
                remaining_s: float) -> tuple[float, float]:
        """Where the swing foot lands (x, y) [m] touching down ``remaining_s`` [s] from now:
        :meth:`plan`'s first step with its timing fixed, in closed form (module docstring;
        plain floats). Raises StepPlanError on a non-finite input or an unknown side."""
        x, y = float(capture_point[0]), float(capture_point[1])
        sx, sy, yaw = (float(v) for v in stance_pose[:3])
        if not all(map(math.isfinite, (x, y, sx, sy, yaw, remaining_s))) or \
                stance not in SIDE_SIGN:
            raise StepPlanError(f"landing({capture_point!r}, {stance!r}, {stance_pose!r}, "
                                f"{remaining_s!r}): expected finite numbers and left/right",
                                field="capture_point")
        cfg = self.cfg
        sgn = -SIDE_SIGN[stance]  # the swing foot's side
        c, s = math.cos(yaw), math.sin(yaw)
        x0, y0 = c * (x - sx) + s * (y - sy), sgn * (c * (y - sy) - s * (x - sx))
        hl, hw = self.foot_half
        f = cfg.cop_fraction
        px, py = f * min(max(x0, -hl), hl), f * min(max(y0, -hw), hw)
        tau = math.exp(self.omega * max(remaining_s, 0.0))
        a = 1.0 - cfg.capture_blend
        wc, wn = cfg.weight_capture, cfg.weight_nominal
        k = 1.0 / (wc * a * a + wn)
        ux, uy = nearest_point(k * wc * a * (px + (x0 - px) * tau),
                               k * (wc * a * (py + (y0 - py) * tau) + wn * cfg.nominal_width_m),
                               self._reach)
        return sx + c * ux - s * sgn * uy, sy + s * ux + c * sgn * uy

    # ------------------------------------------------------------------ planning
    def plan(self, capture_point: np.ndarray, stance: str, stance_pose: np.ndarray,
             swing_pos: np.ndarray, *, elapsed_s: float = 0.0,
             max_steps: int | None = None, duration_s: float | None = None) -> StepPlan:
        """Plan the steps with ``stance`` carrying the robot now (single support, or the foot
        that stays in double support).

        Args:
            capture_point: measured capture point (2,) [m], world.
            stance: "left" or "right".
            stance_pose: stance foot (x, y, yaw) [m, m, rad].
            swing_pos: where the swing foot is now (2,) or (3,) [m] (its xy is used).
            elapsed_s: time already spent in this step [s] (re-planning during the swing):
                the touchdown stays within [step_time_min_s, step_time_max_s] of its start.
            max_steps: plan at most this many steps (default: the config's ``max_steps``).
            duration_s: keep the first step's duration (from its start) [s]: only where it
                lands is planned (re-planning during a swing whose timing is fixed).

        Raises:
            StepPlanError: a non-finite input, an unknown side, ``elapsed_s`` negative or not
                before ``step_time_max_s``, or a QP the solver could not solve.
        """
        t0 = time.perf_counter()
        if stance not in SIDE_SIGN:
            raise StepPlanError(f"unknown stance side {stance!r}: expected left or right",
                                field="stance")
        xi = _finite("capture_point", capture_point, 2)
        st = _finite("stance_pose", stance_pose, 3)
        sw = _finite("swing_pos", np.asarray(swing_pos, dtype=float).reshape(-1)[:2], 2)
        if not (math.isfinite(elapsed_s) and 0.0 <= elapsed_s < self.cfg.step_time_max_s):
            raise StepPlanError(f"{elapsed_s!r} s: expected 0 <= elapsed_s < step_time_max_s "
                                f"= {self.cfg.step_time_max_s} s", field="elapsed_s")
        steps: list[Footstep] = []
        t_start = 0.0
        elapsed = float(elapsed_s)
        side = OTHER_SIDE[stance]
        n_max = self.cfg.max_steps if max_steps is None else max(1, int(max_steps))
        for k in range(n_max):
            step = self._one_step(xi, stance, st, sw, elapsed, t_start,
                                  duration_s if k == 0 else None)
            steps.append(step)
            if step.margin_m >= self.cfg.capture_margin_m or k + 1 == n_max:
                break
            # next step: the new foot carries, the old stance foot swings, after a double
            # support phase with the CoP at the polygon point nearest the capture point
            new_pose = np.array([step.position[0], step.position[1], step.yaw])
            poly = self.double_polygon(st, new_pose)
            xi = predict_capture_point(step.capture_point, poly, self.omega,
                                       self.cfg.double_support_s, self.cfg.cop_fraction)
            sw = st[:2].copy()
            stance, side = side, stance
            st = new_pose
            elapsed = 0.0
            t_start = step.touchdown_s + self.cfg.double_support_s
        last = steps[-1]
        captured = last.margin_m >= self.cfg.capture_margin_m
        self.last_solve_s = dt = time.perf_counter() - t0
        return StepPlan(tuple(steps), captured, not captured, last.capture_point - last.position,
                        max(0.0, self.cfg.capture_margin_m - last.margin_m), dt)

    def plan_from_double(self, capture_point: np.ndarray, left_pose: np.ndarray,
                         right_pose: np.ndarray) -> StepPlan:
        """Plan from double support: both swing feet are tried, the better plan returned
        (captured, then fewer steps, then -- captured -- the stance foot nearer the capture
        point, the loaded one, else the lower first-step cost). A lateral push one step can
        capture steps the outer foot: the inner one may not cross over."""
        t0 = time.perf_counter()
        poses = {"left": left_pose, "right": right_pose}
        best, best_key = None, ()
        # one step each first; the chains only when neither captures (fewer solves)
        firsts = {st: self.plan(capture_point, st, poses[st],
                                np.asarray(poses[OTHER_SIDE[st]], dtype=float)[:2], max_steps=1)
                  for st in ("left", "right")}
        chain = not any(p.captured for p in firsts.values()) and self.cfg.max_steps > 1
        for stance in ("left", "right"):
            plan = firsts[stance] if not chain else self.plan(
                capture_point, stance, poses[stance],
                np.asarray(poses[OTHER_SIDE[stance]], dtype=float)[:2])
            near = -float(np.hypot(*(np.asarray(poses[stance], dtype=float)[:2]
                                     - np.asarray(capture_point, dtype=float))))
            key = (float(plan.captured), -len(plan.steps),
                   near if plan.captured else -plan.steps[0].cost)
            if best is None or key > best_key:
                best, best_key = plan, key
        assert best is not None
        self.last_solve_s = dt = time.perf_counter() - t0
        return StepPlan(best.steps, best.captured, best.needs_more_steps, best.residual,
                        best.residual_m, dt)

    # ------------------------------------------------------------------ one QP
    def _one_step(self, xi: np.ndarray, stance: str, st: np.ndarray, sw: np.ndarray,
                  elapsed: float, t_start: float, duration: float | None = None) -> Footstep:
        cfg = self.cfg
        om = self.omega
        sgn = SIDE_SIGN[OTHER_SIDE[stance]]  # the swing foot's side: +1 left of the stance
        c, s = math.cos(st[2]), math.sin(st[2])
        R = np.array([[c, -s], [s, c]])
        flip = np.array([1.0, sgn])

        def local(pw: np.ndarray) -> np.ndarray:  # world -> stance frame, y' toward the swing
            return (R.T @ (pw - st[:2])) * flip

        x0 = local(xi)
        s0 = local(sw)
        hl, hw = self.foot_half
        p = cfg.cop_fraction * np.clip(x0, (-hl, -hw), (hl, hw))
        d = x0 - p
        t_lo = max(cfg.step_time_min_s - elapsed, 0.0)
        t_hi = cfg.step_time_max_s - elapsed
        if duration is not None:  # the timing is fixed: where only
            t_lo = t_hi = max(duration - elapsed, 0.0)
        tau_nom = math.exp(om * max(cfg.step_time_nominal_s - elapsed, t_lo))
        u_nom = np.array([0.0, cfg.nominal_width_m])
        z = None
        for _ in range(3):
            z = self._solve(p, d, u_nom, tau_nom, t_lo, t_hi)
            t_need = float(np.hypot(*(z[:2] - s0))) / cfg.swing_speed_mps
            t_sol = math.log(max(z[2], 1.0)) / om
            if t_need <= t_sol + 1e-4 or t_lo >= t_hi - 1e-6 or duration is not None:
                break
            t_lo = min(t_need, t_hi - 1e-6)
        assert z is not None
        u = z[:2]
        r = p + d * z[2] - (1.0 - cfg.capture_blend) * u
        cost = (cfg.weight_capture * float(r @ r) + cfg.weight_nominal * float(
            (u - u_nom) @ (u - u_nom)) + cfg.weight_time * ((z[2] - tau_nom) / tau_nom) ** 2)
        T = min(max(math.log(max(z[2], 1.0)) / om, t_lo), t_hi)
        xi_T = p + d * math.exp(om * T)
        pos = st[:2] + R @ (u * flip)
        cp = st[:2] + R @ (xi_T * flip)
        new_pose = np.array([pos[0], pos[1], st[2]])
        margin = signed_margin(cp, self.double_polygon(st, new_pose))
        return Footstep(side=OTHER_SIDE[stance], stance=stance, position=pos, yaw=float(st[2]),
                        duration_s=T + elapsed, touchdown_s=t_start + T, capture_point=cp,
                        margin_m=float(margin), cost=cost)

    def _cost(self, p: np.ndarray, d: np.ndarray, u_nom: np.ndarray,
              tau_nom: float) -> tuple[np.ndarray, np.ndarray]:
        """Upper triangle of 2 P (CSC data in ``_P_ROWS`` order) and 2 q of the QP
        ``1/2 z' (2P) z + (2q)' z``."""
        cfg = self.cfg
        a = 1.0 - cfg.capture_blend
        wc, wn = cfg.weight_capture, cfg.weight_nominal
        wt = cfg.weight_time / (tau_nom * tau_nom)
        # residual r = p + d tau - a u  (capture point minus its target, stance frame)
        # |r|^2 = a^2 |u|^2 - 2 a tau (d.u) + |d|^2 tau^2 - 2 a (p.u) + 2 tau (p.d) + |p|^2
        dx, dy = float(d[0]), float(d[1])
        paa = wc * a * a + wn
        # column by column: (0,0) | (1,1) | (0,2) (1,2) (2,2)
        px = 2.0 * np.array([paa, paa, -wc * a * dx, -wc * a * dy,
                             wc * (dx * dx + dy * dy) + wt])
        q = 2.0 * np.array([-wc * a * p[0] - wn * u_nom[0], -wc * a * p[1] - wn * u_nom[1],
                            wc * float(p @ d) - wt * tau_nom])
        return px, q

    def _solve(self, p: np.ndarray, d: np.ndarray, u_nom: np.ndarray, tau_nom: float,
               t_lo: float, t_hi: float) -> np.ndarray:
        """argmin over z = (ux, uy', tau) (see the module docstring)."""
        cfg = self.cfg
        px, q = self._cost(p, d, u_nom, tau_nom)
        lb = np.array([-cfg.reach_backward_m, self.y_min, math.exp(self.omega * t_lo)])
        ub = np.array([cfg.reach_forward_m, cfg.reach_outward_m, math.exp(self.omega * t_hi)])
        if self.backend == "qpsolvers":
            P = sp.csc_matrix((px, _P_ROWS, _P_PTR), shape=(3, 3))
            prob = qpsolvers.Problem(P + sp.triu(P, 1).T, q, self._G, self._h, lb=lb, ub=ub)
            sol = qpsolvers.solve_problem(prob, solver="osqp", raise_error=False,
                                          **_OSQP_SETTINGS)
            ok = bool(sol.found) and sol.x is not None
            x = None if sol.x is None else np.asarray(sol.x, dtype=float)
        elif self._direct is not None:
            slv = self._direct
            slv.update_data_vec(q=q, l=np.concatenate((self._l_rows, lb)),
                                u=np.concatenate((self._h, ub)))
            slv.update_data_mat(P_x=px, P_i=None, A_x=None, A_i=None)
            slv.solve()
            ok = slv.info.status_val in _OSQP_OK
            x = np.array(slv.solution.x, dtype=float)
        else:
            self._ws.update(Px=px, q=q, l=np.concatenate((_NO_LOWER, lb)),
                            u=np.concatenate((self._h, ub)))
            res = self._ws.solve(raise_error=False)
            ok = res.info.status_val in _OSQP_OK
            x = np.asarray(res.x, dtype=float)
        if not ok or x is None or not np.isfinite(x).all():
            raise StepPlanError(f"step QP not solved by OSQP (p = {p.tolist()}, d = "
                                f"{d.tolist()}, T in [{t_lo:.3f}, {t_hi:.3f}] s)",
                                field="capture_point")
        return np.clip(x, lb, ub)  # OSQP's tolerance may leave a bound violated by ~1e-7
