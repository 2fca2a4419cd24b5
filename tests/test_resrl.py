"""ResRL-MPC: environment specs, gating, alpha = 0 equivalence, the residual bound, reward terms,
the frozen normaliser, and the policy file round trip."""

import math

import numpy as np
import pytest
import torch
from conftest import make_controller, make_sim, make_task
from torchrl.envs.utils import check_env_specs

from micropush.config import make, train_config
from micropush.control.policy_file import PolicyFileError, load_policy, resolve_policy, save_policy
from micropush.control.residual import OBS_DIM, compose
from micropush.learn.env import ResidualPushEnv
from micropush.learn.networks import make_actor, policy_from_actor
from micropush.learn.normalize import ObservationNorm
from micropush.learn.reward import reward
from micropush.rollout import run_episode


def make_env(alpha=0.15, randomize=True, max_steps=3000):
    task = make_task(make_sim(flow=make("flow", "poiseuille")), make("curve", "clover"), randomize=randomize, max_steps=max_steps)
    return ResidualPushEnv(task, make_controller("mpc"), alpha, weights=make("reward", "paper"), gate=True, observe_flow=False,
                           seed=0)


def test_env_specs():
    env = make_env()
    check_env_specs(env)
    td = env.rollout(20)
    assert td["observation"].shape == (20, OBS_DIM)
    assert td["next", "reward"].shape == (20, 1)


def test_terminated_and_truncated_are_apart():
    env = make_env(max_steps=5)
    td = env.rollout(10, break_when_any_done=True)
    last = td[-1]["next"]
    assert bool(last["truncated"]) and not bool(last["terminated"]) and bool(last["done"])


def test_gate_blocks_the_residual_without_contact():
    u_mpc = np.array([10.0, -5.0])
    u, du = compose(u_mpc, np.array([1.0, 1.0]), 0.3, 50.0, contact=False, eps=1e-6, gate=True)
    assert np.array_equal(u, u_mpc) and np.all(du == 0.0)
    env = make_env(randomize=False)
    env.reset_to(0)
    gated = 0
    for _ in range(600):
        contact = env.mpc.contact
        _, _, term, trunc = env.step_numpy(np.array([1.0, -1.0]))
        if not contact:
            gated += 1
            assert np.all(env.info["du"] == 0.0)
        if term or trunc:
            break
    assert gated > 0  # the first steps approach the cell (2 px gap > contact gap)


@pytest.mark.parametrize("alpha", [0.05, 0.15, 0.3])
def test_residual_bound_before_the_envelope(alpha):
    rng = np.random.default_rng(0)
    for _ in range(200):
        u_mpc = rng.uniform(-50, 50, 2)
        a = rng.uniform(-3, 3, 2)  # out-of-range actions are clipped to [-1, 1]
        u, du = compose(u_mpc, a, alpha, 50.0, contact=True, eps=1e-6, gate=True)
        assert np.linalg.norm(u - u_mpc) <= alpha * 50.0 * math.sqrt(2) + 1e-12
        assert np.linalg.norm(u_mpc + du) <= 50.0 + 1e-9  # du is what survives the envelope


def test_alpha_zero_reproduces_the_mpc_exactly():
    def trace(controller):
        task = make_task(make_sim(flow=make("flow", "poiseuille")), make("curve", "square"), max_steps=600)
        return run_episode(task, controller, seed=4)[1]

    mpc = trace(make_controller("mpc"))
    res = trace(make_controller("resrl", mpc=make_controller("mpc"), alpha=0.0))
    for key in ("u_x", "u_y", "cell_x", "cell_y"):
        assert np.array_equal(mpc[key], res[key])


def test_reward_terms_on_hand_made_transitions():
    w, z = make("reward", "paper"), np.zeros(2)
    base = -w.time
    # 1 px closer to the waypoint, on the curve, no residual
    assert reward(w, 3.0, 2.0, 0, 0.0, z, z, "", 50.0) == pytest.approx(base + 5.0)
    # two advances and 2 px off the curve
    assert reward(w, 2.0, 2.0, 2, -2.0, z, z, "", 50.0) == pytest.approx(base + 6.0 - 0.24)
    # a residual of v_max/2 after a zero one: magnitude and smoothness, in units of v_max
    du = np.array([25.0, 0.0])
    assert reward(w, 2.0, 2.0, 0, 0.0, du, z, "", 50.0) == pytest.approx(base - 0.005 * 0.25 - 0.002 * 0.25)
    # terminals: success +8, failure -2, truncation 0
    assert reward(w, 2.0, 2.0, 0, 0.0, z, z, "success", 50.0) == pytest.approx(base + 8.0)
    assert reward(w, 2.0, 2.0, 0, 0.0, z, z, "failure", 50.0) == pytest.approx(base - 2.0)
    assert reward(w, 2.0, 2.0, 0, 0.0, z, z, "truncated", 50.0) == pytest.approx(base)


def test_observation_layout_and_scaling():
    env = make_env(randomize=False)
    o = env.reset()["observation"].numpy()
    obs = env.task.observe()
    assert o.shape == (OBS_DIM,) and o.dtype == np.float32
    assert np.allclose(o[0:2], (obs.p_c - obs.p_r) / 400.0, atol=1e-6)
    assert np.allclose(o[10:12], env.mpc.nominal / 50.0, atol=1e-6)
    assert o[12] in (0.0, 1.0)
    assert np.allclose(o[13:15], obs.tangent, atol=1e-6)


def test_normaliser_is_frozen_in_the_exported_policy(tmp_path):
    norm = ObservationNorm(OBS_DIM)
    norm.update(np.random.default_rng(0).normal(3.0, 2.0, size=(500, OBS_DIM)))
    actor = make_actor(OBS_DIM, 2, [32, 32])
    policy = policy_from_actor(actor, norm.mean, norm.var, [32, 32])
    x = torch.randn(OBS_DIM)
    before = policy(x).clone()
    for _ in range(50):
        policy(torch.randn(OBS_DIM) * 100)  # evaluation never updates the statistics
    assert torch.equal(policy(x), before)
    assert np.allclose(policy.obs_mean.numpy(), norm.mean)
    path = save_policy(policy, tmp_path / "policy.pt")
    loaded = load_policy(path)
    assert torch.equal(loaded(x), before)


def test_unknown_policy_is_a_clear_error():
    with pytest.raises(FileNotFoundError, match="controller.policy='nope' is not allowed: no shipped policy"):
        resolve_policy("nope")
    # a path without a suffix that is not a shipped name is not turned into <path>/policy.pt
    with pytest.raises(FileNotFoundError, match="controller.policy='/etc/passwd' is not allowed: a policy file is a .pt"):
        resolve_policy("/etc/passwd")
    with pytest.raises(FileNotFoundError, match="no such file"):
        resolve_policy("/nonexistent/policy.pt")


def test_corrupt_or_foreign_policy_files_get_one_line_errors(tmp_path):
    garbage = tmp_path / "bad.pt"
    garbage.write_bytes(b"this is not a torch file at all\n" * 10)
    with pytest.raises(PolicyFileError, match=r"bad.pt' is not a policy file: cannot be read as weights") as e:
        load_policy(garbage)
    assert "\n" not in str(e.value)
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(3)}, foreign)
    with pytest.raises(PolicyFileError, match="foreign.pt' is not a policy file: expected a policy.pt"):
        load_policy(foreign)
    wrong = tmp_path / "wrong.pt"
    torch.save({"state_dict": {"mlp.0.weight": torch.zeros(3, 3)}, "hidden": [8], "obs_dim": OBS_DIM}, wrong)
    with pytest.raises(PolicyFileError, match="does not match its own shape record"):
        load_policy(wrong)


class _Payload:
    def __reduce__(self):  # what a malicious pickle does on load
        return (exec, ("import pathlib; pathlib.Path('PWNED').write_text('x')",))


def test_a_policy_file_cannot_run_code_when_loaded(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    evil = tmp_path / "evil.pt"
    torch.save({"state_dict": _Payload(), "hidden": [8], "obs_dim": OBS_DIM}, evil)
    with pytest.raises(PolicyFileError, match="cannot be read as weights"):
        load_policy(evil)
    assert not (tmp_path / "PWNED").exists()


def test_residual_controller_uses_policy_only_in_contact(tmp_path):
    actor = make_actor(OBS_DIM, 2, [32, 32])
    policy = policy_from_actor(actor, np.zeros(OBS_DIM), np.ones(OBS_DIM), [32, 32])
    with torch.no_grad():
        policy.mlp[-1].bias[:2] = 5.0  # a policy that always pushes +x, +y
    path = save_policy(policy, tmp_path / "p.pt")  # no sidecar: nothing records its training's settings ...
    with pytest.raises(ValueError, match="has no sidecar p.json"):
        make_controller("resrl", mpc=make_controller("mpc"), alpha=0.15, policy=str(path))
    # ... so it runs only when the user states that these are its settings
    ctl = make_controller("resrl", mpc=make_controller("mpc"), alpha=0.15, policy=str(path), unrecorded_policy=True)
    task = make_task(make_sim(flow=make("flow", "poiseuille")), make("curve", "circle"), max_steps=300)
    _, tr = run_episode(task, ctl, seed=0)
    du = np.stack([tr["u_x"] - tr["u_nom_x"], tr["u_y"] - tr["u_nom_y"]], axis=1)
    pushing = tr["phase"] == "push"
    assert pushing.any() and (~pushing).any()
    assert np.allclose(du[~pushing], 0.0, atol=1e-6)
    # the residual acts in contact (partly eaten by the envelope when the MPC pushes at full speed)
    assert np.median(np.linalg.norm(du[pushing], axis=1)) > 1.0
    # the trace's action is the policy's, before the bound: tanh(5) on each axis in contact, zero out of it
    action = np.stack([tr["action_x"], tr["action_y"]], axis=1)
    assert np.allclose(action[pushing], np.tanh(5.0), atol=1e-4) and not action[~pushing].any()


def test_training_actions_explore_and_the_exported_policy_does_not(tmp_path):
    from tensordict import TensorDict
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from micropush.learn.sac import SACTrainer

    trainer = SACTrainer(make_env(), train_config(learning_starts=0, hidden=[16, 16], progress=False), tmp_path)
    obs = np.zeros(OBS_DIM, dtype=np.float32)
    actions = np.stack([trainer.act(obs) for _ in range(20)])
    assert actions.std(axis=0).min() > 0.05  # SAC samples its actions while collecting
    assert np.all(np.abs(actions) <= 1.0)
    # the exported policy is the actor's deterministic mode, tanh(loc), on normalised observations
    x = torch.randn(5, OBS_DIM)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        loc = trainer.actor(TensorDict({"observation": torch.as_tensor(trainer.obs_norm(x.numpy()), dtype=torch.float32)},
                                       [5]))["loc"]
    assert torch.allclose(trainer.policy()(x), torch.tanh(loc), atol=1e-6)


def test_base_warmup_stores_the_mpcs_own_transitions_before_learning_starts(tmp_path):
    from micropush.learn.sac import SACTrainer

    stored = {}
    for warmup in ("uniform", "base"):
        cfg = train_config(total_steps=30, learning_starts=30, hidden=[16, 16], progress=False, warmup=warmup)
        trainer = SACTrainer(make_env(), cfg, tmp_path / warmup, hooks=[])
        trainer.train()
        stored[warmup] = trainer.buffer[:30]["action"].numpy()
    assert not stored["base"].any()  # residual 0: the MPC alone, DAWN's value anchor
    assert stored["uniform"].std(axis=0).min() > 0.2  # the paper's uniform exploration


def test_updates_train_the_actor_that_is_exported(tmp_path):
    from tensordict import TensorDict

    from micropush.learn.sac import SACTrainer

    trainer = SACTrainer(make_env(), train_config(hidden=[16, 16], batch_size=8, progress=False), tmp_path)
    for _ in range(50):
        trainer.buffer.add(TensorDict({"observation": torch.randn(OBS_DIM), "action": torch.rand(2) * 2 - 1,
                                       "next": {"observation": torch.randn(OBS_DIM), "reward": torch.randn(1),
                                                "terminated": torch.tensor([False])}}, []))
    before = trainer.policy().mlp[0].weight.clone()
    for _ in range(10):
        trainer.update()
    after = trainer.policy().mlp[0].weight
    assert (after - before).abs().max() > 1e-4
    assert trainer.updates == 10


def test_the_terminal_observation_carries_the_mpcs_command_for_that_state():
    env = make_env(randomize=False, max_steps=40)
    env.reset_to(0)
    prev = None
    while True:
        obs, _, term, trunc = env.step_numpy(np.zeros(2))
        if term or trunc:
            break
        prev = obs
    # u_mpc (entries 10-11) of the final state, not the previous step's reused
    assert not np.array_equal(obs[10:12], prev[10:12])
    assert np.allclose(obs[10:12], env.mpc.nominal / 50.0, atol=1e-6)


def test_a_checkpoint_cut_restarts_the_return_of_the_reward_scaler(tmp_path):
    from micropush.learn.sac import SACTrainer

    cfg = train_config("smoke", total_steps=130, learning_starts=200, checkpoint_every=130, progress=False)
    trainer = SACTrainer(make_env(max_steps=1000), cfg, tmp_path)
    trainer.train()
    assert trainer.episodes == 1  # no episode ended on its own: the only end is the cut at step 130
    assert trainer.rew_scale.ret == 0.0


def test_the_numpy_forward_equals_the_torch_forward():
    from micropush.control.policy_file import NumpyPolicy

    policy = load_policy(resolve_policy("resrl_clover_a015_s0"))
    fast = NumpyPolicy(policy)
    x = np.random.default_rng(0).normal(0.0, 0.5, size=(500, OBS_DIM)).astype(np.float32)
    want = policy(torch.from_numpy(x)).numpy()
    got = np.stack([fast(row) for row in x])
    assert got.shape == want.shape and np.abs(got - want).max() < 1e-4
    assert np.abs(want).max() > 0.5  # the comparison covers actions well away from zero


def test_the_ungated_ablation_acts_in_every_phase_and_the_flow_observation_is_the_17th_input():
    u_mpc = np.array([10.0, -5.0])
    u, du = compose(u_mpc, np.array([1.0, 1.0]), 0.3, 50.0, contact=False, eps=1e-6, gate=False)
    assert np.allclose(du, [15.0, 15.0])
    env = ResidualPushEnv(make_env(randomize=False).task, make_controller("mpc"), 0.3, weights=make("reward", "paper"),
                          observe_flow=True, gate=False)
    check_env_specs(env)
    o = env.reset_to(0)["observation"].numpy()  # the evaluation reset: a 2 px gap, the MPC approaches
    assert o.shape == (17,) and o[16] == pytest.approx(env.task.plant.flow.speed / 50.0, abs=1e-6)
    env.step_numpy(np.array([1.0, 0.0]))
    assert not env.info["contact"] and np.allclose(env.info["du"], [15.0, 0.0])  # approaching, yet the residual acts


def test_the_gymnasium_environment_is_registered_and_passes_the_env_checker():
    gym = pytest.importorskip("gymnasium")
    from gymnasium.utils.env_checker import check_env

    import micropush.learn.gym_env  # noqa: F401 - registers the id

    env = gym.make("micropush/ResidualPush-v0", curve="square", alpha=0.3, overrides=["task.max_steps=50"])
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    again, _ = env.reset(seed=3)
    assert obs.shape == (16,) and np.array_equal(obs, again)
    steps = 0
    while True:
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        steps += 1
        if term or trunc:
            break
    assert steps <= 50 and info["outcome"] in ("success", "failure", "truncated")


def test_the_documented_stable_baselines3_example_trains_a_few_steps():
    pytest.importorskip("stable_baselines3")
    import re
    from pathlib import Path

    guide = (Path(__file__).resolve().parent.parent / "docs" / "training.md").read_text()
    code = re.search(r"```python\n(# Stable-Baselines3.*?)```", guide, re.S).group(1)
    assert len(code.strip().splitlines()) <= 6
    code = code.replace("total_timesteps=2000", "total_timesteps=120").replace("learning_starts=1000", "learning_starts=50")
    scope: dict = {}
    exec(code, scope)  # noqa: S102 - the guide's own example
    assert scope["model"].num_timesteps == 120


def test_the_validation_pairs_the_policy_with_the_mpc_alone_on_the_same_episodes():
    from micropush.learn.validation import Cell, Validation

    task = make_task(make_sim(flow=make("flow", "poiseuille", scale=1.5)), make("curve", "clover"), max_steps=300)
    val = Validation([Cell("clover_1.5", task, make_controller("mpc"))], [1000, 1001], alpha=0.3, gate=True,
                     observe_flow=False, weights=make("reward", "paper"), v_max=50.0, seed=0, n_resamples=2000)
    ref = val.episodes(None)
    rows = [run_episode(task, make_controller("mpc"), s, trace=False)[0] for s in (1000, 1001)]
    assert [r["cte"] for r in ref] == [r["cte_mean"] for r in rows]  # alpha = 0 is the MPC alone
    assert [r["seed"] for r in ref] == [1000, 1001] and {r["cell"] for r in ref} == {"clover_1.5"}
    # the MPC against itself: every paired difference is zero, its interval the point
    same = val.compare(ref, ref)
    assert same["val_cte_diff"] == 0.0 and same["val_cte_diff_lo"] == same["val_cte_diff_hi"] == 0.0
    assert same["val_pairs"] == 2 and same["val_cte"] == same["val_cte_mpc"] == np.mean([r["cte_mean"] for r in rows])
    # a policy one px worse on the first seed and three on the second: the mean of the pairs, inside its interval
    worse = [dict(r, cte=r["cte"] + d) for r, d in zip(ref, (1.0, 3.0))]
    diff = val.compare(worse, ref)
    # (within rounding: x + 3 - x need not be 3.0 exactly for every CTE x)
    lo, hi = diff["val_cte_diff_lo"], diff["val_cte_diff_hi"]
    assert diff["val_cte_diff"] == pytest.approx(2.0) and 1.0 - 1e-12 <= lo <= 2.0 <= hi <= 3.0 + 1e-12


def test_the_bootstrap_interval_is_the_2_5_and_97_5_percentiles_of_resampled_means():
    from micropush.learn.validation import interval

    x = np.random.default_rng(3).normal(size=40)
    lo, hi = interval(x, seed=7, n_resamples=4000)
    rng = np.random.default_rng(11)
    means = x[rng.integers(0, len(x), size=(20000, len(x)))].mean(axis=1)
    want = np.percentile(means, [2.5, 97.5])
    # the same percentiles of an independent resampling, to Monte-Carlo precision
    assert abs(lo - want[0]) < 0.03 and abs(hi - want[1]) < 0.03
    se = x.std(ddof=1) / np.sqrt(len(x))
    assert hi - lo == pytest.approx(2 * 1.96 * se, rel=0.1)  # not a 90% (5/95) interval: that is 1.645 se



def test_the_reward_weights_are_the_papers():
    # Tab. IV of the paper, as literals: a test that derives its expectation from RewardWeights
    # itself cannot see a changed weight
    from hydra.utils import instantiate

    from micropush.config import compose_config

    # the reward group a training builds its weights from (conf/reward/paper.yaml: the one place)
    w = instantiate(compose_config(["mode=train"]).reward)
    assert (w.progress, w.waypoint, w.track, w.time) == (5.0, 3.0, 0.12, 0.002)
    assert (w.residual, w.residual_smooth, w.success, w.failure) == (0.005, 0.002, 8.0, 2.0)
    w = make("reward", "paper")
    z = np.zeros(2)
    # a step that moves nothing costs exactly the time penalty; each other term one at a time
    assert reward(w, 2.0, 2.0, 0, 0.0, z, z, "", 50.0) == -0.002
    assert reward(w, 3.0, 2.0, 1, 1.0, z, z, "", 50.0) == pytest.approx(5.0 + 3.0 - 0.12 - 0.002)
    assert reward(w, 2.0, 2.0, 0, 0.0, np.array([50.0, 0.0]), z, "", 50.0) == pytest.approx(-0.002 - 0.005 - 0.002)
    assert reward(w, 2.0, 2.0, 0, 0.0, z, z, "success", 50.0) == pytest.approx(8.0 - 0.002)
    assert reward(w, 2.0, 2.0, 0, 0.0, z, z, "failure", 50.0) == pytest.approx(-2.0 - 0.002)


def test_training_resets_differ_and_repeat_from_the_training_seed(tmp_path):
    from micropush.learn.sac import SACTrainer

    def first_episodes(seed, n=5):
        env = make_env(max_steps=50)
        SACTrainer(env, train_config(seed=seed, hidden=[8, 8], progress=False), tmp_path / str(seed))
        starts = []
        for _ in range(n):
            obs = env.reset()["observation"].numpy()
            starts.append((env.episode_seed, np.array(env.task.plant.cell_xy), obs))
        return starts

    a, again, other = first_episodes(3), first_episodes(3), first_episodes(4)
    seeds = [s for s, _, _ in a]
    assert len(set(seeds)) == 5  # every reset is a new episode ...
    cells = np.array([c for _, c, _ in a])
    assert len({tuple(np.round(c, 6)) for c in cells}) == 5  # ... with another randomised start
    # ... and the sequence is the training seed's: the same again, another for another seed
    assert seeds == [s for s, _, _ in again]
    assert all(np.array_equal(x, y) for (_, _, x), (_, _, y) in zip(a, again))
    assert not set(seeds) & {s for s, _, _ in other}


def test_the_gymnasium_environment_refuses_bad_names_and_non_finite_actions_in_one_line():
    import gymnasium as gym

    import micropush.learn.gym_env  # noqa: F401 - registers the id

    for kwargs, named in (({"curve": "nope"}, "curve=nope"), ({"flow": "nah"}, "flow=nah"),
                          ({"alpha": 2.0}, "controller.alpha=2.0")):
        with pytest.raises(ValueError, match=named) as e:
            gym.make("micropush/ResidualPush-v0", **kwargs)
        assert "\n" not in str(e.value)
    env = make_env(max_steps=20)
    env.reset()
    for bad in ([np.nan, 0.0], [0.0, np.inf]):
        with pytest.raises(ValueError, match="must be finite"):
            env.step_numpy(np.array(bad))


def test_the_loop_calls_its_hooks_in_order_and_writes_only_what_they_write(tmp_path):
    from micropush.learn.hooks import Checkpoint, Hook, default_hooks
    from micropush.learn.sac import SACTrainer

    calls = []

    class Record(Hook):
        def at_start(self, trainer):
            calls.append(("start", trainer.step))

        def after_step(self, trainer):
            calls.append(("step", trainer.step))

        def at_end(self, trainer):
            calls.append(("end", trainer.step))

    cfg = train_config(total_steps=6, learning_starts=2, batch_size=2, hidden=[16, 16], progress=False,
                       resume=False, checkpoint_every=4)
    trainer = SACTrainer(make_env(max_steps=100), cfg, tmp_path / "hooked", hooks=[Record()])
    trainer.train()
    assert calls == [("start", 0), *(("step", k) for k in range(1, 7)), ("end", 6)]
    assert list((tmp_path / "hooked").iterdir()) == []  # no checkpoint, log or policy without their hooks
    trainer = SACTrainer(make_env(max_steps=100), cfg, tmp_path / "checkpointed", hooks=[Checkpoint(4)])
    trainer.train()
    assert (tmp_path / "checkpointed" / "checkpoint" / "state.pt").is_file()
    from micropush.control.policy_file import read_sidecar

    # the checkpoint of step 4 exported its policy; with no Export hook the run's end adds none
    assert read_sidecar(tmp_path / "checkpointed" / "policy.pt")["steps"] == 4
    assert [type(h).__name__ for h in default_hooks(cfg, None)] == ["Checkpoint", "Export"]
