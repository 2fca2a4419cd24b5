"""Mutation check: does the suite fail when the code is wrong? (`make mutants`; not part of `make test`)

Each mutant is a one-line bug (an exact text, found once in its file, replaced by another) with the
test files most likely to catch it. For each: apply it, run those tests (`-x`, no slow tests), put
the file back, and count it killed when the tests fail. It prints one line per mutant and the kill
rate, exits 1 if any mutant survives, and leaves the tree as it found it (every file is restored in
a `finally`, and the run refuses to start on a file with uncommitted changes, so `git checkout`
would undo anything a hard kill left).

    python tests/mutants.py              # all of them
    python tests/mutants.py reach flow   # those whose name contains one of the words
"""

from __future__ import annotations

import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Mutant:
    name: str
    path: str  # relative to the repository root
    old: str  # must occur exactly once in the file
    new: str
    tests: tuple[str, ...]  # pytest arguments: files or node ids


LOOP = ("tests/test_learning_loop.py",)
PREDICT = ("tests/test_predictor.py",)
OBSERVE = ("tests/test_observer.py",)
MUTANTS = (
    # delay compensation and the drift observer
    Mutant("predictor ignores the actuation lag", "micropush/sensing/predictor.py",
           "                vx += lag * (ux - vx)\n                vy += lag * (uy - vy)\n                sx += vx * h",
           "                vx, vy = ux, uy\n                sx += vx * h", PREDICT),
    Mutant("predictor one command short", "micropush/sensing/predictor.py",
           "self._sent = deque(((0.0, 0.0),) * self.frames, maxlen=self.frames)",
           "self._sent = deque(((0.0, 0.0),) * (self.frames - 1), maxlen=max(1, self.frames - 1))", PREDICT),
    Mutant("PID gain not discretised", "micropush/control/pid.py",
           "    return (1.0 - contraction ** (dt / tuned_dt)) / dt", "    return gain", PREDICT),
    Mutant("observer forgets the cell's share", "micropush/sensing/observer.py",
           "        mx = (w_c * (rx - last[0]) + w_r * (cx - last[2]) - w_c * sx) / dt",
           "        mx = (w_c * (rx - last[0]) - w_c * sx) / dt", OBSERVE),
    # the learning loop's wiring
    Mutant("update bootstraps from the current observation", "micropush/learn/sac.py",
           'obs, next_obs, term = norm(batch["observation"]), norm(batch["next", "observation"]), batch["next", "terminated"]',
           'obs, next_obs, term = norm(batch["observation"]), norm(batch["observation"]), batch["next", "terminated"]', LOOP),
    Mutant("target networks at 10x tau", "micropush/learn/sac.py",
           "return loss, fused, SoftUpdate(loss, tau=cfg.tau)", "return loss, fused, SoftUpdate(loss, tau=10 * cfg.tau)", LOOP),
    Mutant("reward scale from the reward, not the return", "micropush/learn/normalize.py",
           "self.stats.update(np.array([self.ret]))", "self.stats.update(np.array([r]))", LOOP),
    Mutant("a terminated transition bootstraps", "micropush/learn/fused_loss.py",
           "target = reward + self.gamma * (~terminated).to(reward.dtype) * next_value",
           "target = reward + self.gamma * next_value", LOOP),
    Mutant("update ignores the reward scale", "micropush/learn/sac.py",
           "r = torch.as_tensor(self.rew_scale(r.numpy()), dtype=torch.float32)", "r = r", LOOP),
    Mutant("collect stores a truncation as a termination", "micropush/learn/sac.py",
           '"terminated": torch.tensor([term])}', '"terminated": torch.tensor([term or trunc])}', LOOP),
    Mutant("the observation normaliser fed the next observation", "micropush/learn/sac.py",
           "self.obs_norm.update(obs)", "self.obs_norm.update(next_obs)", LOOP),
    Mutant("the reward scale's return runs on through a truncation", "micropush/learn/sac.py",
           "self.rew_scale.observe(r, term or trunc)", "self.rew_scale.observe(r, term)", LOOP),
    # physics and the envelope
    Mutant("envelope at 0.9 v_max", "micropush/sim/actuation.py",
           "scale = min(1.0, v_max / (math.hypot(ux, uy) + eps))", "scale = min(1.0, 0.9 * v_max / (math.hypot(ux, uy) + eps))",
           ("tests/test_physics.py",)),
    Mutant("mu_s swapped with mu_k", "micropush/sim/simulator.py",
           "h_nf, h_touch, ell, mu_s, mu_k = self.h_nf, self.h_touch, self.ell, self.mu_s, self.mu_k",
           "h_nf, h_touch, ell, mu_s, mu_k = self.h_nf, self.h_touch, self.ell, self.mu_k, self.mu_s",
           ("tests/test_physics.py",)),
    Mutant("flow target not clipped", "micropush/sim/flow.py",
           "self.target = min(max(target, self.low), self.high)", "self.target = target",
           ("tests/test_flow.py",)),
    # the task
    Mutant("CTE sign flipped", "micropush/task/waypoints.py",
           "return (px - wx) * -ty + (py - wy) * tx", "return (px - wx) * ty - (py - wy) * tx",
           ("tests/test_task.py",)),
    Mutant("reach radius doubled", "micropush/task/waypoints.py",
           "self.r_wp = float(reach_radius)", "self.r_wp = 2.0 * float(reach_radius)",
           ("tests/test_task.py",)),
    Mutant("reach at < r_wp instead of <=", "micropush/task/waypoints.py",
           "if not math.hypot(cx - wx, cy - wy) <= self.r_wp:", "if not math.hypot(cx - wx, cy - wy) < self.r_wp:",
           ("tests/test_task.py",)),
    Mutant("a NaN position reaches the waypoint", "micropush/task/waypoints.py",
           "if not math.hypot(cx - wx, cy - wy) <= self.r_wp:", "if math.hypot(cx - wx, cy - wy) > self.r_wp:",
           ("tests/test_no_wrong_result.py::test_a_nan_position_reaches_no_waypoint",)),
    Mutant("no finite-state guard", "micropush/task/pushing.py",
           "        if bad:\n            return self._invalid(bad)", "        if False:\n            return self._invalid(bad)",
           ("tests/test_no_wrong_result.py",)),
    # the camera's tracker
    Mutant("objects in contact located as if apart", "micropush/sensing/tracker.py",
           "< self.img_r + self.img_c + 8.0", "< 0.0",
           ("tests/test_camera.py::test_the_tracker_is_accurate_through_an_episode_of_contact",)),
    Mutant("the Kalman filter ignores its measurements", "micropush/sensing/estimator.py",
           "kp, kv = self.p / s, self.c / s", "kp, kv = 0.0 * s, 0.0 * s",
           ("tests/test_camera.py::test_the_tracker_is_accurate_through_an_episode_of_contact",)),
    # seeding
    Mutant("one seed stream for task and controller", "micropush/seeding.py",
           "return np.random.default_rng(task_ss), np.random.default_rng(controller_ss)",
           "return np.random.default_rng(task_ss), np.random.default_rng(task_ss)",
           ("tests/test_seeding.py",)),
    Mutant("every episode seeded 0", "micropush/seeding.py",
           "task_ss, controller_ss = np.random.SeedSequence(seed).spawn(2)",
           "task_ss, controller_ss = np.random.SeedSequence(0).spawn(2)",
           ("tests/test_seeding.py",)),
    Mutant("episodes ignore their seed", "micropush/rollout.py",
           "task_rng, controller_rng = episode_rngs(seed)", "task_rng, controller_rng = episode_rngs(0)",
           ("tests/test_seeding.py",)),
    # the controllers
    Mutant("contact gate dropped", "micropush/control/residual.py",
           "if (gate and not contact) or alpha == 0.0:", "if alpha == 0.0:",
           ("tests/test_resrl.py",)),
    Mutant("residual bound x1.1", "micropush/control/residual.py",
           "du = alpha * v_max * np.clip(np.asarray(action, dtype=float), -1.0, 1.0)",
           "du = 1.1 * alpha * v_max * np.clip(np.asarray(action, dtype=float), -1.0, 1.0)",
           ("tests/test_resrl.py",)),
    Mutant("condensed MPC cell weight x1.1", "micropush/control/mpc_problem.py",
           "q = (2.0 * dt) * (W.cell * self.w_c * (Lt @ cell) @ nn",
           "q = (2.0 * dt) * (1.1 * W.cell * self.w_c * (Lt @ cell) @ nn",
           ("tests/test_mpc.py",)),
    Mutant("policy normaliser updating at evaluation", "micropush/control/policy_file.py",
           "x = np.clip((np.asarray(obs, dtype=np.float64) - self.mean) * self.inv_std, -self.clip, self.clip).astype(np.float32)",
           "self.mean = 0.99 * self.mean + 0.01 * np.asarray(obs); "
           "x = np.clip((np.asarray(obs, dtype=np.float64) - self.mean) * self.inv_std, -self.clip, self.clip).astype(np.float32)",
           ("tests/test_resrl.py",)),
    # learning
    Mutant("reward config's time weight +10%", "conf/reward/paper.yaml",
           "time: 0.002 ", "time: 0.0022",
           ("tests/test_resrl.py",)),
    Mutant("training resets from a fixed generator", "micropush/learn/env.py",
           "return self.reset_to(int(self._seed_rng.integers(2**31)))",
           "return self.reset_to(int(np.random.default_rng(0).integers(2**31)))",
           ("tests/test_resrl.py",)),
    Mutant("validation difference reversed", "micropush/learn/validation.py",
           "diff = ours - theirs", "diff = theirs - ours",
           ("tests/test_resrl.py",)),
    Mutant("validation interval from the mean up", "micropush/learn/validation.py",
           "_, lo, hi = bootstrap_ci(x, np.random.default_rng(seed), n_boot=n_resamples)",
           "lo, _, hi = bootstrap_ci(x, np.random.default_rng(seed), n_boot=n_resamples)",
           ("tests/test_resrl.py", "-k", "bootstrap or validation")),
    # statistics
    Mutant("bootstrap percentiles 5/95", "micropush/stats.py",
           "return float(np.nanpercentile(d, 2.5, method=lo)), float(np.nanpercentile(d, 97.5, method=hi))",
           "return float(np.nanpercentile(d, 5, method=lo)), float(np.nanpercentile(d, 95, method=hi))",
           ("tests/test_analysis.py", "-k", "not redraw and not small_multirun")),
    Mutant("stratified bootstrap percentiles of the point", "analysis/stats.py",
           "lo, hi = percentile_interval(values)", "lo, hi = percentile_interval(point)",
           ("tests/test_stress_analysis.py",)),
)


def apply(m: Mutant) -> str:
    """Write the mutant into its file; returns the original text."""
    path = ROOT / m.path
    text = path.read_text()
    count = text.count(m.old)
    if count != 1:
        raise SystemExit(f"mutant {m.name!r}: its text occurs {count} times in {m.path} (must be once): update the list")
    path.write_text(text.replace(m.old, m.new))
    return text


def run(m: Mutant) -> tuple[bool, float]:
    """(killed, seconds) of one mutant; the file is restored whatever happens."""
    original = apply(m)
    t0 = time.perf_counter()
    try:
        p = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-m", "not slow", *m.tests],
                           cwd=ROOT, capture_output=True, text=True)
    finally:
        (ROOT / m.path).write_text(original)
    # 1: a test failed; 2-4: the suite could not run the mutated code (an error is a kill too);
    # 5: no test ran, which must not count as a kill
    return p.returncode not in (0, 5), time.perf_counter() - t0


def main(words: list[str]) -> int:
    chosen = [m for m in MUTANTS if not words or any(w in m.name for w in words)]
    if not chosen:
        raise SystemExit(f"no mutant's name contains any of {words}; names: " + "; ".join(m.name for m in MUTANTS))
    dirty = subprocess.run(["git", "status", "--porcelain", "--", *sorted({m.path for m in chosen})], cwd=ROOT,
                           capture_output=True, text=True).stdout.strip()
    if dirty:
        raise SystemExit(f"uncommitted changes in files the mutants edit (commit or stash them first):\n{dirty}")
    start = time.perf_counter()
    killed = 0
    for i, m in enumerate(chosen, 1):
        caught, seconds = run(m)
        killed += caught
        print(f"[{i:2d}/{len(chosen)}] {'caught  ' if caught else 'SURVIVED'} {m.name} ({m.path}; {' '.join(m.tests)}; {seconds:.0f} s)",
              flush=True)
    print(f"{killed} of {len(chosen)} mutants caught ({100 * killed / len(chosen):.0f}%) in {time.perf_counter() - start:.0f} s")
    return 0 if killed == len(chosen) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
