"""``xirl collect --policy checkpoint:RUN``: demos of a trained SAC policy.

A tiny SAC run (200 transitions, 16-wide nets) is trained once; its policy rarely
solves anything, so the tests check what it does either way: the demos kept and
given up match an independent replay of the policy, and the recorded actions are the
actor's deterministic actions on the stacked states (made solvable where needed by an
env that puts the debris in the goal on some seeds, which the actor does not see).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from conftest import tiny_rl_config
from pydantic import ValidationError
from typer.testing import CliRunner

import xirl_core.data.collect as collect_mod
from xirl_cli.main import app
from xirl_core.config import CollectConfig
from xirl_core.config.rl import RLConfig
from xirl_core.data import collect_dataset, list_videos
from xirl_core.data.collect import resolve_policy
from xirl_core.data.seeding import attempt_seeds
from xirl_core.errors import CollectError, RunError
from xirl_core.rl import make_agent, make_rl_env, train_sac
from xirl_core.rl.checkpoint_policy import load_checkpoint_policy, locate_checkpoint

FRAME_STACK = 3
SOLVE_AT = 4  # the step at which SolveOnEvenSeeds solves the task


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    config = tiny_rl_config(
        steps=200,
        max_episode_steps=20,
        eval_every=200,
        eval_episodes=1,
        eval_videos=0,
        log_every=200,
        frame_stack=FRAME_STACK,
    )
    return train_sac(config, tmp_path_factory.mktemp("sac") / "run")


def agent_of(run: Path):
    """The run's SAC agent, loaded without checkpoint_policy (the reference)."""
    config = RLConfig.load_yaml(run / "config.yaml")
    agent = make_agent(config.sac, 16 * FRAME_STACK, 2, torch.device("cpu"))
    state = torch.load(run / "checkpoints" / "latest.pt", weights_only=True)
    agent.load_state_dict(state["agent"])
    return agent


def stacked(states: np.ndarray, t: int, k: int = FRAME_STACK) -> np.ndarray:
    """StackStates' observation after t steps: s_{t-k+1} ... s_t, s_0 repeated at first."""
    return np.concatenate([states[max(0, t - k + 1 + i)] for i in range(k)])


def tiny(out: Path, run: Path, **overrides) -> CollectConfig:
    """A small collect of ``run``'s policy, resolved as the command does (once)."""
    base = dict(
        policy=f"checkpoint:{run}",
        num_demos=3,
        out=out,
        image_size=32,
        max_steps=15,
        max_attempts=2,
        valid_fraction=0.0,
    )
    return resolve_policy(CollectConfig(**{**base, **overrides}))[0]


def replay_solved(run: Path, seed: int, demo: int, attempt: int, max_steps: int) -> bool:
    """Whether the run's deterministic policy solves this attempt, in the RL env."""
    agent = agent_of(run)
    env = make_rl_env("longstick", frame_stack=FRAME_STACK, max_episode_steps=max_steps)
    obs, _ = env.reset(seed=attempt_seeds(seed, "longstick", demo, attempt).env_seed)
    while True:
        obs, _, terminated, truncated, info = env.step(agent.act(obs[None], True)[0])
        if info["eval_score"] >= 1.0:
            return True
        if terminated or truncated:
            return False


class SolveOnEvenSeeds(gym.Wrapper):
    """In an episode with an even reset seed, the debris are put in the goal before the
    physics of step SOLVE_AT, so that step solves the task (the actions stay the
    policy's; the recorded states show the jump)."""

    def reset(self, *, seed=None, options=None):
        self.solve, self.t = seed is not None and seed % 2 == 0, 0
        return self.env.reset(seed=seed, options=options)

    def step(self, action):
        self.t += 1
        if self.solve and self.t == SOLVE_AT:
            for i, debris in enumerate(self.env.unwrapped.debris):
                debris.body.position = (-0.5 + 0.5 * i, 0.96)
                debris.body.velocity = (0.0, 0.0)
        return self.env.step(action)


# -- the policy ----------------------------------------------------------------------------
def test_policy_sees_what_the_agent_saw_and_acts_deterministically(run):
    policy = load_checkpoint_policy(run)
    agent = agent_of(run)
    env = make_rl_env("longstick", frame_stack=FRAME_STACK)
    for seed in (3, 4):  # two episodes: reset empties the stack
        obs, _ = env.reset(seed=seed)
        policy.reset(env.unwrapped, np.random.default_rng(0))
        for _ in range(6):
            action = policy.act(env.unwrapped)
            np.testing.assert_array_equal(policy.last_observation, obs)  # = StackStates
            np.testing.assert_allclose(action, agent.act(obs[None], True)[0], atol=1e-6)
            obs = env.step(action)[0]


@pytest.mark.parametrize("where", ["run", "checkpoints", "file"])
def test_run_folder_checkpoints_folder_or_file(run, where):
    path = {"run": run, "checkpoints": run / "checkpoints"}.get(
        where, run / "checkpoints" / "latest.pt"
    )
    ckpt = locate_checkpoint(path)
    assert ckpt.run_dir == run.resolve() and ckpt.embodiment == "longstick"
    given = CollectConfig(policy=f"checkpoint:{path}")  # validation reads no file
    assert given.policy == f"checkpoint:{path}" and len(given.embodiments) == 4
    cfg, found = resolve_policy(given)  # the command's up-front check
    assert found == ckpt
    assert cfg.policy == f"checkpoint:{run.resolve() / 'checkpoints' / 'latest.pt'}"
    assert cfg.embodiments == ["longstick"]  # the run's, by default
    assert CollectConfig.from_yaml(cfg.to_yaml()) == cfg
    assert resolve_policy(cfg) == (cfg, ckpt)


# -- collecting ----------------------------------------------------------------------------
def test_kept_demos_record_the_actors_actions(tmp_path, run, monkeypatch):
    original = collect_mod.make_collect_env
    monkeypatch.setattr(collect_mod, "make_collect_env", lambda *a: SolveOnEvenSeeds(original(*a)))
    cfg = tiny(tmp_path / "ds", run, num_demos=4, max_attempts=2)
    events = {}
    summary = collect_dataset(cfg, on_event=lambda e: events.__setitem__(e.index, e))
    agent = agent_of(run)
    for i in range(4):
        even = [attempt_seeds(0, "longstick", i, j).env_seed % 2 == 0 for j in range(2)]
        if any(even):
            assert events[i].status == "kept" and events[i].attempts == even.index(True) + 1
        else:
            assert events[i].status == "failed" and events[i].attempts == 2
    kept = list_videos(cfg.out)
    assert len(kept) == sum(e.status == "kept" for e in events.values()) > 0
    for record in kept:
        states, actions = record.load_states(), record.load_actions()
        assert len(actions) == SOLVE_AT and record.load_rewards()[-1] == 1.0
        expected = agent.act(np.stack([stacked(states, t) for t in range(len(actions))]), True)
        np.testing.assert_allclose(actions, expected, atol=1e-6)
    settings = summary.manifest["settings"]
    assert settings["policy"] == cfg.policy and len(settings["policy_sha256"]) == 64


@pytest.mark.slow  # a worker pool replaying the policy
def test_outcome_matches_the_policy_with_two_workers(tmp_path, run):
    """Real envs, worker processes: kept and failed demos are what the policy achieves
    (each attempt replayed in the RL env), written the same as by one process."""
    cfg = tiny(tmp_path / "two", run, workers=2)
    events = []
    summary = collect_dataset(cfg, on_event=events.append)
    for e in events:
        solved = [replay_solved(run, 0, e.index, j, cfg.max_steps) for j in range(2)]
        if any(solved):
            assert e.status == "kept" and e.attempts == solved.index(True) + 1
        else:
            assert e.status == "failed" and e.attempts == 2
    stats = summary.stats("longstick")
    assert stats["demos"] + stats["failed"] == 3
    one = collect_dataset(tiny(tmp_path / "one", run, workers=1)).manifest
    assert one["embodiments"] == summary.manifest["embodiments"]
    assert json.loads((cfg.out / "dataset.json").read_text())["settings"]["policy"] == cfg.policy


def test_a_retrained_checkpoint_is_not_mixed_into_a_dataset(tmp_path, run):
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    cfg = tiny(tmp_path / "ds", copy, num_demos=1, max_attempts=1)
    collect_dataset(cfg)
    path = copy / "checkpoints" / "latest.pt"
    state = torch.load(path, weights_only=True)
    state["agent"]["actor"]["net.0.bias"] += 1.0
    torch.save(state, path)
    with pytest.raises(CollectError, match="policy_sha256"):
        collect_dataset(tiny(tmp_path / "ds", copy, num_demos=2, max_attempts=1))


def test_embodiment_is_checked_again_when_changed_later(tmp_path, run):
    cfg = tiny(tmp_path / "ds", run)
    changed = CollectConfig(**{**cfg.to_dict(), "embodiments": ["longstick", "gripper"]})
    with pytest.raises(CollectError, match="can collect longstick only"):
        resolve_policy(changed)
    with pytest.raises(CollectError, match="can collect longstick only"):
        collect_dataset(changed)
    assert not (cfg.out / "dataset.json").exists()


def test_validation_reads_no_file(tmp_path):
    """The config checks a checkpoint policy's form only; the file checks are the
    command's, once (resolve_policy)."""
    missing = tmp_path / "nope"
    cfg = CollectConfig(policy=f"checkpoint:{missing}", embodiments="gripper")
    assert cfg.policy == f"checkpoint:{missing}"
    with pytest.raises(ValidationError, match="checkpoint:PATH needs a path"):
        CollectConfig(policy="checkpoint: ")
    with pytest.raises(RunError, match="does not exist"):
        resolve_policy(cfg)
    with pytest.raises(ValueError, match="need its policy_sha256"):
        cfg.generator_settings()
    assert cfg.generator_settings("ab")["policy_sha256"] == "ab"


# -- errors: one line from the CLI ---------------------------------------------------------
@pytest.mark.parametrize(
    ("target", "extra", "needles"),
    [
        ("/nope", [], ["checkpoint:/nope", "does not exist"]),
        ("", [], ["needs a path"]),
        ("{empty}", [], ["{empty} is not an RL run", "no config.yaml", "no latest.pt"]),
        ("{foreign}", [], ["is not an RL run", "no RL run config"]),
        ("{untrained}", [], ["has no checkpoint"]),
        ("{run}", ["--embodiments", "gripper"], ["longstick policy", "not gripper"]),
        ("{damaged}", [], ["latest.pt is corrupt", "not tensors and plain values"]),
    ],
)
def test_bad_checkpoints_are_one_error_line(tmp_path, run, target, extra, needles):
    (tmp_path / "empty").mkdir()
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "config.yaml").write_text("num_demos: 3\n")
    (tmp_path / "untrained").mkdir()
    shutil.copy(run / "config.yaml", tmp_path / "untrained" / "config.yaml")
    shutil.copytree(run, tmp_path / "damaged")
    (tmp_path / "damaged" / "checkpoints" / "latest.pt").write_bytes(b"not a checkpoint")
    names = ("empty", "foreign", "untrained", "damaged")
    target = target.format(run=run, **{n: tmp_path / n for n in names})
    out = tmp_path / "ds"
    args = ["collect", "--out", str(out), "--num-demos", "1", "--policy", f"checkpoint:{target}"]
    result = CliRunner().invoke(app, [*args, *extra])
    assert result.exit_code == 1, result.output
    assert result.stderr.startswith("error: ") and result.stderr.count("\n") == 1, result.stderr
    assert "Traceback" not in result.output
    for needle in needles:
        assert needle.format(empty=tmp_path / "empty") in result.stderr
    assert not (out / "dataset.json").exists()  # refused before writing anything


def test_cli_collects_with_a_checkpoint(tmp_path, run):
    out = tmp_path / "ds"
    args = ["--out", str(out), "--num-demos", "1", "--max-attempts", "1", "--max-steps", "10"]
    args += ["--image-size", "32"]
    result = CliRunner().invoke(app, ["collect", "--policy", f"checkpoint:{run}", *args])
    assert result.exit_code == 0, result.output
    assert f"policy checkpoint:{run.resolve()}/checkpoints/latest.pt" in result.stdout
    assert "longstick" in result.stdout and "gripper" not in result.stdout
