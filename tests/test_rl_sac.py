"""SAC's pieces: the critic target (bootstrapping on truncation), the networks, one
update, bf16 precision, and the replay buffer."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from pydantic import ValidationError

from xirl_core.config.rl import SACConfig
from xirl_core.models.precision import resolve_precision
from xirl_core.rl import SAC, ReplayBuffer, critic_target, make_agent, networks
from xirl_core.rl.networks import DoubleCritic, SquashedGaussianActor, mlp, mlp_forward

OBS, ACT = 6, 2


def filled_buffer(n: int = 64, seed: int = 0) -> ReplayBuffer:
    rng = np.random.default_rng(seed)
    buf = ReplayBuffer(128, OBS, ACT)
    buf.add(
        rng.standard_normal((n, OBS)),
        rng.uniform(-1, 1, (n, ACT)),
        rng.uniform(0, 1, n),
        rng.standard_normal((n, OBS)),
        np.zeros(n),
    )
    return buf


# -- the critic target -----------------------------------------------------------------
def test_target_bootstraps_unless_terminated():
    r = torch.tensor([1.0, 1.0])
    terminated = torch.tensor([0.0, 1.0])  # a truncated step is stored as 0: it bootstraps
    next_q = torch.tensor([10.0, 10.0])
    next_log_prob = torch.tensor([-2.0, -2.0])
    target = critic_target(r, terminated, next_q, next_log_prob, alpha=0.5, discount=0.9)
    # 1 + 0.9 * (10 - 0.5 * -2) = 10.9 ; a terminated step keeps only its reward.
    torch.testing.assert_close(target, torch.tensor([10.9, 1.0]))


def constant_q(critic, value: float) -> None:
    """Make both Q-networks output ``value`` whatever their input."""
    with torch.no_grad():
        for q in (critic.q1, critic.q2):
            q[-1].weight.zero_()
            q[-1].bias.fill_(value)


@pytest.mark.parametrize("precision", ["fp32", "bf16"])
@pytest.mark.parametrize(("terminated", "bootstraps"), [(0.0, True), (1.0, False)])
def test_update_bootstraps_unless_the_stored_flag_says_terminated(
    terminated, bootstraps, precision
):
    agent = SAC(
        OBS, ACT, hidden_sizes=[8], discount=0.9, init_temperature=1e-6, precision=precision
    )
    constant_q(agent.critic, 0.0)
    constant_q(agent.critic_target, 100.0)
    batch = filled_buffer().sample(32, np.random.default_rng(0))
    batch.rewards[:] = 0.0
    batch.terminated[:] = terminated
    loss = float(agent.update(batch)["train/critic_loss"])
    # Q = 0 and r = 0, so each of the two critics' MSE is the squared target:
    # 0.9 * 100 (alpha ~ 0) when bootstrapping, 0 when terminated.
    assert loss == pytest.approx(2 * 90.0**2 if bootstraps else 0.0, rel=1e-3, abs=1e-6)


# -- networks ----------------------------------------------------------------------------
def test_mlp_is_orthogonal_with_zero_biases():
    net = mlp(5, [16, 16], 3)
    for layer in net:
        if isinstance(layer, torch.nn.Linear):
            assert torch.all(layer.bias == 0)
            w = layer.weight
            gram = w @ w.T if w.shape[0] <= w.shape[1] else w.T @ w
            torch.testing.assert_close(gram, torch.eye(gram.shape[0]), atol=1e-5, rtol=0)


def test_actor_log_std_stays_in_range_and_actions_in_the_box():
    actor = SquashedGaussianActor(OBS, ACT, [16], log_std_min=-5.0, log_std_max=2.0)
    obs = 100.0 * torch.randn(256, OBS)  # large inputs push the raw log-std far out
    _, log_std = actor(obs)
    assert log_std.min() >= -5.0 and log_std.max() <= 2.0
    action, log_prob = actor.sample(obs)
    assert action.shape == (256, ACT) and log_prob.shape == (256,)
    assert action.abs().max() <= 1.0 and torch.isfinite(log_prob).all()


def test_log_prob_matches_torch_tanh_transformed_gaussian():
    torch.manual_seed(0)
    actor = SquashedGaussianActor(OBS, ACT, [16])
    obs = torch.randn(64, OBS)
    torch.manual_seed(1)
    action, log_prob = actor.sample(obs)
    mu, log_std = actor(obs)
    dist = torch.distributions.TransformedDistribution(
        torch.distributions.Normal(mu, log_std.exp()),
        [torch.distributions.TanhTransform(cache_size=1)],
    )
    torch.manual_seed(1)
    pre = mu + torch.randn_like(mu) * log_std.exp()
    torch.testing.assert_close(torch.tanh(pre), action)
    expected = dist.base_dist.log_prob(pre).sum(-1) - torch.log1p(-(torch.tanh(pre) ** 2)).sum(-1)
    torch.testing.assert_close(log_prob, expected, atol=1e-4, rtol=1e-4)


def test_deterministic_action_is_tanh_of_the_mean():
    agent = SAC(OBS, ACT, hidden_sizes=[8])
    obs = np.random.default_rng(0).standard_normal((5, OBS)).astype(np.float32)
    mu, _ = agent.actor(torch.from_numpy(obs))
    np.testing.assert_allclose(agent.act(obs, deterministic=True), torch.tanh(mu).detach(), 1e-6)
    assert agent.act(obs).shape == (5, ACT)


def test_double_critic_gives_two_values_per_row():
    q1, q2 = DoubleCritic(OBS, ACT, [8])(torch.randn(4, OBS), torch.randn(4, ACT))
    assert q1.shape == q2.shape == (4,)
    assert not torch.equal(q1, q2)  # two independent initialisations


# -- one update ------------------------------------------------------------------------------
def test_one_update_changes_every_trained_parameter_and_reports_metrics():
    torch.manual_seed(0)
    agent = SAC(OBS, ACT, hidden_sizes=[16], critic_target_update_every=1)
    before = {
        name: [p.detach().clone() for p in module.parameters()]
        for name, module in [
            ("actor", agent.actor),
            ("critic", agent.critic),
            ("target", agent.critic_target),
        ]
    }
    alpha = agent.alpha.item()
    metrics = agent.update(filled_buffer().sample(32, np.random.default_rng(0)))
    assert set(metrics) >= {
        "train/critic_loss",
        "train/actor_loss",
        "train/alpha",
        "train/alpha_loss",
        "train/entropy",
    }
    assert all(torch.isfinite(v) for v in metrics.values())
    for name, module in [
        ("actor", agent.actor),
        ("critic", agent.critic),
        ("target", agent.critic_target),
    ]:
        for old, new in zip(before[name], module.parameters(), strict=True):
            assert not torch.equal(old, new), name
    assert agent.alpha.item() != alpha
    assert agent.updates == 1


def test_target_critics_move_only_every_second_update_and_by_tau():
    agent = SAC(OBS, ACT, hidden_sizes=[16], tau=0.5, critic_target_update_every=2)
    buf, rng = filled_buffer(), np.random.default_rng(0)
    target0 = [p.clone() for p in agent.critic_target.parameters()]
    agent.update(buf.sample(16, rng))
    for old, new in zip(target0, agent.critic_target.parameters(), strict=True):
        assert torch.equal(old, new)
    agent.update(buf.sample(16, rng))
    for old, new, online in zip(
        target0, agent.critic_target.parameters(), agent.critic.parameters(), strict=True
    ):
        torch.testing.assert_close(new, 0.5 * old + 0.5 * online)


def test_state_dict_round_trip_restores_the_agent():
    agent = SAC(OBS, ACT, hidden_sizes=[8])
    agent.update(filled_buffer().sample(16, np.random.default_rng(0)))
    other = SAC(OBS, ACT, hidden_sizes=[8], init_temperature=0.5)
    other.load_state_dict(agent.state_dict())
    obs = np.ones((2, OBS), np.float32)
    np.testing.assert_array_equal(other.act(obs, True), agent.act(obs, True))
    assert other.alpha.item() == agent.alpha.item() and other.updates == 1


# -- precision -------------------------------------------------------------------------------
def test_a_cpu_without_bf16_units_runs_autocasts_linear(monkeypatch):
    # oneDNN refuses the fused bf16 call on such a CPU (an AMD EPYC without AVX512-BF16)
    monkeypatch.setattr(networks, "cpu_has_bf16_units", lambda: False)
    net = mlp(OBS, [8], 2)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        out = mlp_forward(net, torch.randn(4, OBS, requires_grad=True))
    assert out.dtype == torch.bfloat16
    assert type(out.grad_fn).__name__ == "AddmmBackward0"


def test_fused_bf16_layers_give_autocast_values_and_gradients():
    torch.manual_seed(0)
    net = mlp(OBS, [32, 32], 3)
    with torch.no_grad():
        for p in net.parameters():
            p.normal_()  # non-zero biases too
    x = torch.randn(16, OBS, requires_grad=True)
    results = []
    for forward in (net, lambda v: mlp_forward(net, v)):
        net.zero_grad(set_to_none=True)
        x.grad = None
        with torch.autocast("cpu", dtype=torch.bfloat16):
            out = forward(x)
        assert out.dtype == torch.bfloat16  # the products ran in bf16
        out.float().square().sum().backward()
        results.append([out.detach().float(), x.grad, *(p.grad for p in net.parameters())])
    if networks._fused_bf16_available():  # oneDNN and bf16 units: the fused layers ran
        assert type(out.grad_fn).__name__ == "_LinearBF16Backward"
    for a, b in zip(*results, strict=True):
        assert b.dtype == torch.float32
        torch.testing.assert_close(b, a, rtol=1e-2, atol=1e-2 * float(a.abs().max()))
    with torch.no_grad():  # outside autocast: plain fp32
        torch.testing.assert_close(mlp_forward(net, x), net(x), rtol=0, atol=0)


def test_bf16_keeps_parameters_optimiser_state_and_metrics_fp32():
    agent = SAC(OBS, ACT, hidden_sizes=[16], critic_target_update_every=1, precision="bf16")
    metrics = agent.update(filled_buffer().sample(32, np.random.default_rng(0)))
    assert {v.dtype for v in metrics.values()} == {torch.float32}
    for module in (agent.actor, agent.critic, agent.critic_target):
        assert {p.dtype for p in module.parameters()} == {torch.float32}
    for opt in (agent.actor_opt, agent.critic_opt, agent.alpha_opt):
        states = [t for st in opt.state.values() for t in st.values()]
        assert states and {t.dtype for t in states} == {torch.float32}
    assert agent.log_alpha.dtype == torch.float32
    mu, log_std = agent.actor(torch.randn(4, OBS))
    assert mu.dtype == log_std.dtype == torch.float32


def learn_bandit(precision: str, updates: int = 150, seed: int = 0) -> float:
    """One-step problem (terminated transitions): reward -|a - tanh(s[:A])|^2 from random
    actions; returns the mean squared error of the learned deterministic action."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    n = 2048
    obs = rng.standard_normal((n, OBS)).astype(np.float32)
    actions = rng.uniform(-1, 1, (n, ACT)).astype(np.float32)
    rewards = -np.square(actions - np.tanh(obs[:, :ACT])).sum(1)
    buf = ReplayBuffer(n, OBS, ACT)
    buf.add(obs, actions, rewards, obs, np.ones(n))
    agent = SAC(
        OBS, ACT, hidden_sizes=[32, 32], lr=3e-3, init_temperature=0.01, precision=precision
    )
    for _ in range(updates):
        agent.update(buf.sample(64, rng))
    test = rng.standard_normal((512, OBS)).astype(np.float32)
    best = np.tanh(test[:, :ACT])
    return float(np.square(agent.act(test, deterministic=True) - best).sum(1).mean())


@pytest.mark.slow  # two learning runs compared
@pytest.mark.usefixtures("one_thread")
def test_bf16_learns_a_bandit_as_fp32_does():
    fp32, bf16 = learn_bandit("fp32"), learn_bandit("bf16")
    # A uniform random policy scores ~1.45 here; both reach ~0.025.
    assert fp32 < 0.1 and bf16 < 0.1
    assert abs(bf16 - fp32) < 0.05


def test_make_agent_resolves_the_configured_precision():
    cpu = torch.device("cpu")
    for name in ("fp32", "bf16", "auto"):
        agent = make_agent(SACConfig(hidden_sizes=[8], precision=name), OBS, ACT, cpu)
        assert agent.precision == resolve_precision(name, cpu)
    assert SACConfig().precision == "auto"
    with pytest.raises(ValidationError, match="precision"):
        SACConfig(precision="fp16")


def test_loading_an_unfused_optimiser_state_keeps_the_fused_adam():
    agent = SAC(OBS, ACT, hidden_sizes=[8])
    agent.update(filled_buffer().sample(16, np.random.default_rng(0)))
    state = agent.state_dict()
    for name in ("actor_opt", "critic_opt", "alpha_opt"):  # as checkpoint format 1 wrote
        for group in state[name]["param_groups"]:
            group["fused"], group["foreach"] = None, None
    other = SAC(OBS, ACT, hidden_sizes=[8])
    other.load_state_dict(state)
    for opt in (other.actor_opt, other.critic_opt, other.alpha_opt):
        assert all(g["fused"] is True for g in opt.param_groups)
    other.update(filled_buffer().sample(16, np.random.default_rng(1)))
    assert other.updates == 2


# -- replay buffer ---------------------------------------------------------------------------
def test_buffer_sample_shapes_and_dtypes():
    batch = filled_buffer().sample(10, np.random.default_rng(0))
    assert batch.obs.shape == batch.next_obs.shape == (10, OBS)
    assert batch.actions.shape == (10, ACT)
    assert batch.rewards.shape == batch.terminated.shape == (10,)
    assert {a.dtype for a in vars(batch).values()} == {np.dtype(np.float32)}


def test_buffer_is_a_ring_and_keeps_arrival_order():
    buf = ReplayBuffer(5, 1, 1)
    for start in (0, 3):
        v = np.arange(start, start + 3, dtype=np.float32)
        buf.add(v[:, None], v[:, None], v, v[:, None], np.zeros(3))
    assert len(buf) == 5 and buf.added == 6 and buf.pos == 1
    assert buf.arrays["rewards"].tolist() == [5, 1, 2, 3, 4]
    grown = buf.resized(8)
    assert grown.arrays["rewards"][: len(grown)].tolist() == [1, 2, 3, 4, 5]


def test_buffer_refuses_mismatched_rows():
    with pytest.raises(ValueError, match=r"obs must have shape \(2, 6\), got \(2, 5\)"):
        ReplayBuffer(4, OBS, ACT).add(
            np.zeros((2, 5)), np.zeros((2, ACT)), np.zeros(2), np.zeros((2, OBS)), np.zeros(2)
        )


def test_buffer_save_and_load(tmp_path):
    buf = filled_buffer(n=40)
    buf.save(tmp_path / "b")
    assert sorted(p.suffix for p in (tmp_path / "b").iterdir()).count(".npy") == 5
    back = ReplayBuffer.load(tmp_path / "b")
    assert (back.capacity, back.size, back.pos, back.added) == (128, 40, 40, 40)
    for name, arr in buf.arrays.items():
        np.testing.assert_array_equal(back.arrays[name], arr)
