"""The SAC loop's semantics, so that a wrong training fails a test rather than a study: the target
networks' soft update, the critic's target from the stored transition (a terminated one does not
bootstrap), what `update` feeds the loss, the normalisers on known streams, and a small task SAC
must learn in a few thousand steps."""

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded

from micropush.config import train_config
from micropush.learn.normalize import ObservationNorm, RewardScale
from micropush.learn.sac import SACTrainer


class TargetBandit:
    """A one-step task: observe x ~ U[-1, 1]^2, act a in [-1, 1]^2, reward -|a - x / 2|^2, episode over.
    The best policy is a = x / 2 (reward 0); a uniform random one scores about -0.83."""

    obs_dim = 2
    action_spec = Bounded(low=-1.0, high=1.0, shape=(2,))

    def __init__(self):
        self.rng = np.random.default_rng(0)
        self.x = np.zeros(2)

    def seed_episodes(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    @property
    def episode_stream_state(self) -> dict:
        return self.rng.bit_generator.state

    @episode_stream_state.setter
    def episode_stream_state(self, state: dict) -> None:
        self.rng.bit_generator.state = state

    def reset(self) -> TensorDict:
        self.x = self.rng.uniform(-1.0, 1.0, size=2)
        return TensorDict({"observation": torch.from_numpy(self.x.copy())}, [])

    def step_numpy(self, action):
        r = -float(np.sum((np.asarray(action) - self.x / 2) ** 2))
        return self.x.copy(), r, True, False


def trainer(tmp_path, **values) -> SACTrainer:
    settings = {"hidden": [64, 64], "batch_size": 64, "learning_starts": 200, "total_steps": 400, "progress": False}
    cfg = train_config("smoke", **{**settings, **values})
    return SACTrainer(TargetBandit(), cfg, tmp_path, hooks=[])


def test_the_target_networks_move_by_exactly_tau_toward_the_online_ones(tmp_path):
    t = trainer(tmp_path, tau=0.05)
    t.train(evaluate=False)  # some updates: online and target networks differ
    online = t.loss.qvalue_network_params.flatten_keys().clone()
    target = t.loss.target_qvalue_network_params.flatten_keys().clone()
    assert any(not torch.equal(online[k], target[k]) for k in online.keys())
    t.target.step()
    after = t.loss.target_qvalue_network_params.flatten_keys()
    for k in online.keys():
        torch.testing.assert_close(after[k], 0.95 * target[k] + 0.05 * online[k], rtol=1e-6, atol=1e-7)


def batch(t: SACTrainer, n: int = 64, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    obs, next_obs = torch.rand(n, 2, generator=g) * 2 - 1, torch.rand(n, 2, generator=g) * 2 - 1
    action, reward = torch.rand(n, 2, generator=g) * 2 - 1, torch.rand(n, 1, generator=g)
    return obs, action, reward, next_obs


def q_loss(t: SACTrainer, obs, action, reward, next_obs, term, seed=0) -> float:
    torch.manual_seed(seed)  # the next action is sampled: the same draw each time
    return float(t.fused(obs, action, reward, next_obs, term)["loss_qvalue"].detach())


def test_a_terminated_transition_does_not_bootstrap_and_a_truncated_one_does(tmp_path):
    t = trainer(tmp_path)
    t.train(evaluate=False)
    obs, action, reward, next_obs = batch(t)
    done, going = torch.ones(len(obs), 1, dtype=torch.bool), torch.zeros(len(obs), 1, dtype=torch.bool)
    elsewhere = next_obs.flip(0)
    # terminated: the target is the reward alone, whatever the next observation
    assert q_loss(t, obs, action, reward, next_obs, done) == q_loss(t, obs, action, reward, elsewhere, done)
    # not terminated (a truncation stores terminated = False): it bootstraps from the next observation
    assert q_loss(t, obs, action, reward, next_obs, going) != q_loss(t, obs, action, reward, elsewhere, going)
    # and from the reward
    assert q_loss(t, obs, action, reward, next_obs, done) != q_loss(t, obs, action, reward + 1.0, next_obs, done)


def test_an_update_feeds_the_loss_the_stored_next_observation_and_the_scaled_reward(tmp_path):
    t = trainer(tmp_path)
    t.train(evaluate=False)
    # the bandit's stored next observation equals its observation: store transitions where it differs
    for i in range(200):
        obs, nxt = np.random.default_rng(i).uniform(-1, 1, size=(2, 2))
        t.buffer.add(TensorDict({"observation": torch.from_numpy(obs), "action": torch.zeros(2),
                                 "next": {"observation": torch.from_numpy(nxt), "reward": torch.tensor([float(i % 7)]),
                                          "terminated": torch.tensor([i % 2 == 0])}}, batch_size=[]))
        t.rew_scale.observe(float(i % 7), i % 2 == 0)
    state = {k: v.clone() for k, v in t.loss.state_dict().items()}
    gen, rng = t.sample_gen.get_state(), torch.get_rng_state()
    got = t.update()["loss_qvalue"]
    # the same batch and draws, by hand, on the networks as they were before the update
    t.loss.load_state_dict(state)
    t.sample_gen.set_state(gen)
    torch.set_rng_state(rng)
    b = t.buffer.sample()
    norm = lambda x: torch.as_tensor(t.obs_norm(x.numpy()), dtype=torch.float32)  # noqa: E731
    reward = torch.as_tensor(t.rew_scale(b["next", "reward"].numpy()), dtype=torch.float32)
    want = t.fused(norm(b["observation"]), b["action"], reward, norm(b["next", "observation"]), b["next", "terminated"])
    assert got == pytest.approx(float(want["loss_qvalue"].detach()), rel=1e-6)


def test_the_observation_normaliser_follows_its_definition_on_a_known_stream():
    stream = np.random.default_rng(1).normal([3.0, -2.0], [0.5, 4.0], size=(5000, 2))
    norm = ObservationNorm(2)
    for x in stream[:2500]:
        norm.update(x)
    norm.update(stream[2500:])  # one at a time or in a block: the same statistics
    np.testing.assert_allclose(norm.mean, stream.mean(axis=0), rtol=1e-6)
    np.testing.assert_allclose(norm.var, stream.var(axis=0), rtol=1e-6)
    np.testing.assert_allclose(norm(stream[:3]), (stream[:3] - stream.mean(0)) / np.sqrt(stream.var(0) + 1e-8), rtol=1e-5)


def test_the_reward_scale_is_the_std_of_the_running_discounted_return():
    gamma, rewards = 0.9, np.random.default_rng(2).uniform(-1, 2, size=3000)
    dones = np.arange(3000) % 50 == 49
    scale = RewardScale(gamma)
    returns, ret = [], 0.0
    for r, d in zip(rewards, dones):
        scale.observe(r, d)
        ret = ret * gamma + r
        returns.append(ret)
        if d:
            ret = 0.0
    np.testing.assert_allclose(scale.stats.var, np.var(returns), rtol=1e-3)
    assert scale(1.0) == pytest.approx(1.0 / np.sqrt(np.var(returns) + 1e-8), rel=1e-3)


def test_sac_learns_a_small_task_in_a_few_thousand_steps(tmp_path):
    t = trainer(tmp_path, total_steps=3000, learning_starts=500, updates_per_step=1, update_every=1, seed=0,
                reward_norm=False)
    t.train(evaluate=False)
    policy = t.policy()
    x = np.random.default_rng(9).uniform(-1, 1, size=(500, 2))
    a = policy(torch.from_numpy(x)).numpy()
    learned = -np.sum((a - x / 2) ** 2, axis=1).mean()
    assert learned > -0.05, learned  # random actions score about -0.83


class Scripted:
    """An episode stream whose every value is distinct and known: episode e starts at (100 e, -1);
    its step k returns (100 e + k, k), reward 10 e + k + 0.5, terminated at k = 3 in even
    episodes, truncated at k = 2 in odd ones."""

    obs_dim = 2
    action_spec = Bounded(low=-1.0, high=1.0, shape=(2,))

    def __init__(self):
        self.e, self.k, self.returned = -1, 0, []

    def seed_episodes(self, seed: int) -> None:
        pass

    def reset(self) -> TensorDict:
        self.e, self.k = self.e + 1, 0
        return TensorDict({"observation": torch.tensor([100.0 * self.e, -1.0], dtype=torch.float64)}, [])

    def step_numpy(self, action):
        self.k += 1
        term = self.e % 2 == 0 and self.k == 3
        trunc = self.e % 2 == 1 and self.k == 2
        out = (np.array([100.0 * self.e + self.k, float(self.k)]), 10.0 * self.e + self.k + 0.5, term, trunc)
        self.returned.append((np.asarray(action).copy(), *out))
        return out


def test_collect_stores_what_the_environment_returned_field_by_field(tmp_path):
    """Each stored transition is the observation the action was taken on, that action, and the
    environment's next observation and reward; `terminated` is the environment's termination alone
    (a truncation is stored as not terminated, so that it bootstraps); the observation normaliser is
    fed the observation acted on, the reward scale each reward with the episode's end (either kind)."""
    env = Scripted()
    t = SACTrainer(env, train_config("smoke", hidden=[8, 8], batch_size=4, learning_starts=100, total_steps=100,
                                     progress=False), tmp_path, hooks=[])
    fed_obs, fed_rew = [], []
    update, observe = t.obs_norm.update, t.rew_scale.observe
    t.obs_norm.update = lambda x: (fed_obs.append(np.array(x, copy=True)), update(x))[1]
    t.rew_scale.observe = lambda r, done: (fed_rew.append((r, done)), observe(r, done))[1]
    t.obs = env.reset()["observation"].numpy()
    acted_on = []
    for _ in range(12):
        acted_on.append(t.obs.copy())
        t.collect()
    stored = t.buffer.storage[:12]
    for i, (action, nxt, r, term, trunc) in enumerate(env.returned):
        assert np.array_equal(stored["observation"][i].numpy(), acted_on[i])
        assert np.allclose(stored["action"][i].numpy(), action)
        assert np.array_equal(stored["next", "observation"][i].numpy(), nxt)
        assert float(stored["next", "reward"][i]) == pytest.approx(r)
        assert bool(stored["next", "terminated"][i]) is bool(term), (i, term, trunc)
        assert np.array_equal(fed_obs[i], acted_on[i])
        assert fed_rew[i] == (r, term or trunc)
    assert any(trunc for *_, trunc in env.returned) and any(term for *_, term, _ in env.returned)
    assert t.episodes == sum(term or trunc for *_, term, trunc in env.returned)
    # after an episode's end the next transition starts from the new episode's first observation
    ends = [i for i, (*_, term, trunc) in enumerate(env.returned) if term or trunc]
    assert all(acted_on[i + 1][1] == -1.0 for i in ends if i + 1 < len(acted_on))
