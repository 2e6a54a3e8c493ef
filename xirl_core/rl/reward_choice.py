"""From what a user types (``--reward tcc``) to the reward settings of an RL run.

``env`` is the env's sparse reward and ``debris_height`` the hand-made dense reference;
any other name is a representation algorithm (``xirl_core.algos.ALGORITHMS``), whose
reward is that of a pretraining run of it: ``--pretrained RUN``, or by default the run
``xirl pretrain --holdout EMB --algo ALGO`` writes. The run is checked here, before an
RL run folder exists: it must be a pretraining run of that algorithm with the goal
``xirl embed-goal`` writes, and a usable one (``check_reward``: not the goal of an
encoder that learned nothing), else the message says which command makes what is
missing.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from xirl_core.config.rl import BUILT_IN_REWARDS
from xirl_core.errors import RewardError
from xirl_core.registry import unknown_name_message

BUILT_IN = BUILT_IN_REWARDS
PRETRAIN_ROOT = Path("runs/pretrain")


def default_pretrained(algo: str, embodiment: str) -> Path:
    """Where ``xirl pretrain --holdout EMBODIMENT --algo ALGO`` writes by default."""
    return PRETRAIN_ROOT / f"{algo}-holdout-{embodiment}"


def reward_layer(
    reward: str,
    embodiment: str,
    pretrained: Path | None = None,
    env_reward_weight: float | None = None,
    check_run: bool = True,
) -> dict[str, Any]:
    """The RLConfig settings (``reward``, ``reward_run``, ``env_reward_weight``) for a
    ``--reward`` name; raises RewardError naming the command that fixes a missing piece.

    ``check_run=False`` skips the checks of the pretraining run: a sweep plans RL runs
    whose reward run an earlier cell of the sweep has yet to make."""
    from xirl_core.algos import ALGORITHMS

    name = reward.strip().lower()
    if name in BUILT_IN:
        if pretrained is not None:
            raise RewardError(f"--pretrained is for learned rewards, not --reward {name}")
        if env_reward_weight is not None:
            raise RewardError(
                f"--env-reward-weight adds the env reward to a learned one, not to --reward {name}"
            )
        return {"reward": name}
    if name not in ALGORITHMS:
        raise RewardError(unknown_name_message("reward", reward, [*BUILT_IN, *ALGORITHMS]))
    algo = ALGORITHMS.canonical(name)
    run = Path(pretrained) if pretrained is not None else default_pretrained(algo, embodiment)
    if check_run:
        _check_run(run, algo, embodiment)
    weight = env_reward_weight or 0.0
    layer: dict[str, Any] = {"reward": "learned+env" if weight > 0 else "learned"}
    layer["reward_run"] = str(run)
    if weight > 0:
        layer["env_reward_weight"] = weight
    return layer


def _check_run(run: Path, algo: str, embodiment: str) -> None:
    from xirl_core import run_folder as rf
    from xirl_core.folder_kinds import PRETRAINING_RUN
    from xirl_core.reward.goal import REWARD_FILE
    from xirl_core.reward.model import check_reward

    make = f"`xirl pretrain --holdout {embodiment} --algo {algo} --out {run}`"
    if not (run / rf.CONFIG_FILE).is_file():
        if not run.exists():
            raise RewardError(f"no pretraining run at {run}: make it with {make}")
        raise RewardError(
            f"{run} is not a pretraining run (no {rf.CONFIG_FILE}): make one with "
            f"{_make_elsewhere(run, algo, embodiment)}"
        )
    trained = rf.read_config(run, PRETRAINING_RUN).algo
    if trained != algo:
        raise RewardError(
            f"{run} was pretrained with --algo {trained}, not {algo}; use --reward {trained} "
            f"or make a {algo} run with {_make_elsewhere(run, algo, embodiment)}"
        )
    if not (run / REWARD_FILE).is_file():
        raise RewardError(f"{run} has no goal embedding: run `xirl embed-goal {run}` first")
    check_reward(run)  # a reward of an encoder that learned nothing, before any RL


def _make_elsewhere(taken: Path, algo: str, embodiment: str) -> str:
    """The pretrain command for a folder that exists but is not the run wanted: it goes
    to the default folder (``taken`` would be refused, or is someone's data), and a
    dataset given as the run is most likely the one to train on."""
    from xirl_core.data.dataset import list_splits

    data = f" --data {taken}" if taken.is_dir() and "train" in list_splits(taken) else ""
    default = default_pretrained(algo, embodiment)
    return (
        f"`xirl pretrain{data} --holdout {embodiment} --algo {algo} --out {default}`, "
        f"which --reward {algo} then finds without --pretrained"
    )
