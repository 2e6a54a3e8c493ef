"""The one registry helper: lookups, aliases, the one error format, help texts; and every
registry of xirl_core built on it."""

from __future__ import annotations

import pytest

from xirl_core.errors import RewardError, XirlError
from xirl_core.registry import Registry, UnknownNameError, spoken_list, unknown_name_message


def fruit() -> Registry[int]:
    return Registry(
        "fruit",
        {"apple": 1, "pear": 2, "plum": 3},
        aliases={"malus": "apple"},
        descriptions={"pear": "the green one"},
    )


def test_lookups_and_the_mapping():
    reg = fruit()
    assert reg.get("apple") == reg.get("malus") == reg["malus"] == 1
    assert reg.names() == ("apple", "malus", "pear", "plum") == tuple(reg) == reg.keys()
    assert reg.primary_names() == ("apple", "pear", "plum")
    assert len(reg) == 4 and "malus" in reg and "kiwi" not in reg and ["x"] not in reg
    assert reg.items()[:2] == [("apple", 1), ("malus", 1)] and dict(reg)["plum"] == 3
    with pytest.raises(KeyError):
        reg["kiwi"]


def test_one_error_format():
    reg = fruit()
    message = "unknown fruit 'kiwi'; known: apple, malus, pear, plum"
    assert reg.unknown("kiwi") == message == unknown_name_message("fruit", "kiwi", reg)
    for lookup in (reg.get, reg.canonical):
        with pytest.raises(UnknownNameError) as caught:
            lookup("kiwi")
        assert str(caught.value) == message
        assert isinstance(caught.value, XirlError) and isinstance(caught.value, ValueError)
    with pytest.raises(UnknownNameError, match=r"unknown fruit \['apple'\]"):
        reg.get(["apple"])
    rewards = Registry("reward", {"a": 1}, error=RewardError)
    with pytest.raises(RewardError, match="unknown reward 'b'; known: a"):
        rewards.get("b")


def test_canonical_resolves_aliases_and_case():
    reg = fruit()
    assert reg.canonical("malus") == "apple" and reg.canonical("pear") == "pear"
    with pytest.raises(UnknownNameError):
        reg.canonical(" PEAR ")
    assert reg.canonical(" PEAR ", fold_case=True) == "pear"
    assert reg.canonical("Malus", fold_case=True) == "apple"


def test_registration():
    reg = fruit()
    reg.register("fig", 4, description="sweet")
    reg.add_alias("ficus", "fig")
    assert reg.get("ficus") == 4 and reg.names()[-2:] == ("fig", "ficus")
    for bad in (lambda: reg.register("pear", 5), lambda: reg.add_alias("pear", "fig")):
        with pytest.raises(ValueError, match="registered already"):
            bad()
    with pytest.raises(ValueError, match="alias 'x' of no fruit"):
        reg.add_alias("x", "kiwi")
    with pytest.raises(ValueError, match="descriptions of no entry: kiwi"):
        Registry("fruit", {"apple": 1}, descriptions={"kiwi": "?"})
    names = Registry.of_names("colour", ("red", "blue"))
    assert names.canonical("red") == "red" and names.get("blue") is None


def test_help_texts():
    reg = fruit()
    assert reg.spoken() == "apple (alias malus), pear (the green one) or plum"
    assert reg.spoken("and", names=["plum", "pear"]) == "plum and pear (the green one)"
    assert spoken_list(["a"]) == "a" and spoken_list([]) == "" and spoken_list("ab") == "a or b"
    assert spoken_list("abc", None) == "a, b, c" and reg.spoken(None, names=["plum"]) == "plum"


def test_implemented_by_takes_the_names_and_refuses_a_mismatch():
    names = Registry.of_names("colour", ("red", "blue"), aliases={"rouge": "red"})
    impl = names.implemented_by({"blue": 2, "red": 1}, error=RewardError)
    assert impl.names() == ("red", "rouge", "blue") and impl.get("rouge") == 1
    with pytest.raises(RewardError, match="unknown colour 'green'"):
        impl.get("green")
    with pytest.raises(ValueError, match="missing: blue; not named: green"):
        names.implemented_by({"red": 1, "green": 3})


def test_every_implementation_registry_has_exactly_its_configs_names():
    """The configs validate against names registries (no torch); the implementations
    are built from them, so the two list the same names, aliases and order."""
    from xirl_core.algos import ALGORITHMS
    from xirl_core.config.algorithms import ALGORITHM_SETTINGS
    from xirl_core.config.fields import DISTANCE_NAMES
    from xirl_core.config.losses import TCC_LOSS_TYPES, TCC_SIMILARITIES
    from xirl_core.config.pretrain import ENCODER_NAMES
    from xirl_core.config.rl import REWARD_KIND_NAMES
    from xirl_core.losses.tcc import LOSS_TYPES, SIMILARITIES
    from xirl_core.models.encoders import ENCODERS
    from xirl_core.reward.distances import DISTANCES
    from xirl_core.rl.rewards import REWARDS

    pairs = [
        (ALGORITHM_SETTINGS, ALGORITHMS),
        (ENCODER_NAMES, ENCODERS),
        (REWARD_KIND_NAMES, REWARDS),
        (DISTANCE_NAMES, DISTANCES),
        (TCC_LOSS_TYPES, LOSS_TYPES),
        (TCC_SIMILARITIES, SIMILARITIES),
    ]
    for names, members in pairs:
        assert names.names() == members.names() and names.kind == members.kind
    for name, cls in ALGORITHMS.items():  # each class carries its config-side settings
        settings = ALGORITHM_SETTINGS[name]
        assert cls.loss_config is settings.loss_config and cls.trains == settings.trains
        assert cls.presets is settings.presets and cls.required_model is settings.required_model
