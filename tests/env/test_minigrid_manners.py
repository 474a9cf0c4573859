"""Importing escagent leaves MiniGrid alone: every stock MiniGrid environment has the same
observation space under every MiniGrid wrapper before and after (it widened MiniGrid's global
tables: 20 -> 29 one-hot channels); every MiniGrid wrapper works on EscGridEnv, or refuses it
when built, naming its ``escagent.env.wrappers`` variant, which works."""

from __future__ import annotations

import inspect
import json
import subprocess
import sys
from typing import Any

import gymnasium
import pytest
from escagent.env import EscGridEnv, make
from escagent.env import wrappers as escwrappers
from escagent.env.minigrid_tables import COLOR_TO_IDX, OBJECT_TO_IDX
from minigrid import wrappers
from minigrid.minigrid_env import MiniGridEnv

#: Runs in a fresh interpreter: spaces of every stock env under every wrapper, before and after
#: importing escagent and playing an EscGridEnv episode.
PROBE = r"""
import inspect, json, warnings
import gymnasium, minigrid
import minigrid.wrappers as w
warnings.simplefilter("ignore")
WRAPPERS = [c for _, c in sorted(vars(w).items()) if inspect.isclass(c)
            and issubclass(c, gymnasium.Wrapper) and c.__module__ == "minigrid.wrappers"]
IDS = sorted(i for i in gymnasium.registry if i.startswith("MiniGrid-"))

def spaces():
    out = {}
    for env_id in IDS:
        env = gymnasium.make(env_id)
        for wrapper in WRAPPERS:
            try:
                out[f"{env_id}|{wrapper.__name__}"] = repr(wrapper(env).observation_space)
            except Exception as err:
                out[f"{env_id}|{wrapper.__name__}"] = f"error {type(err).__name__}"
        env.close()
    probe = w.OneHotPartialObsWrapper(gymnasium.make("MiniGrid-Empty-5x5-v0"))
    out["onehot-reset"] = list(probe.reset(seed=0)[0]["image"].shape)
    return out

before = spaces()
import escagent, escagent.env
env = escagent.env.make("lvl_12")
env.reset(seed=0)
for a in (2, 2, 1, 2):
    env.step(a)
after = spaces()
print(json.dumps({"before": before, "after": after, "wrappers": len(WRAPPERS), "ids": len(IDS)}))
"""


def test_stock_environments_are_unchanged_under_every_wrapper() -> None:
    done = subprocess.run(
        [sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=600, check=True
    )
    data = json.loads(done.stdout)
    assert data["ids"] >= 50 and data["wrappers"] >= 15
    changed = {k: (v, data["after"][k]) for k, v in data["before"].items() if data["after"][k] != v}
    assert changed == {}
    assert data["after"]["onehot-reset"] == [7, 7, 20]  # 11 types + 6 colours + 3 states


def test_escgrid_codes_extend_the_stock_tables_without_touching_them() -> None:
    from minigrid.core import constants as mg

    assert len(mg.OBJECT_TO_IDX) == 11 and len(mg.COLOR_TO_IDX) == 6
    assert all(OBJECT_TO_IDX[k] == v for k, v in mg.OBJECT_TO_IDX.items())
    assert all(COLOR_TO_IDX[k] == v for k, v in mg.COLOR_TO_IDX.items())
    assert {"crate", "button", "buttondoor", "keydoor", "falsewall"} <= set(OBJECT_TO_IDX)


#: Every wrapper class MiniGrid ships, by name.
STOCK = {
    name: cls
    for name, cls in sorted(vars(wrappers).items())
    if inspect.isclass(cls)
    and issubclass(cls, gymnasium.Wrapper)
    and cls.__module__ == "minigrid.wrappers"
}
#: Arguments a stock wrapper cannot do without.
REQUIRED: dict[str, dict[str, Any]] = {"NoDeath": {"no_death_types": ("lava",)}}


def _play(env: gymnasium.Env[Any, Any]) -> None:
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    for action in (2, 1, 2, 2, 0, 2):
        obs, *_ = env.step(action)
        assert env.observation_space.contains(obs), "observation outside its space"


def test_every_stock_wrapper_works_on_escgrid_or_has_a_variant() -> None:
    assert len(STOCK) >= 15
    assert set(STOCK) == set(escwrappers.STOCK_WORKS) | set(escwrappers.ALTERNATIVES)
    assert not set(escwrappers.STOCK_WORKS) & set(escwrappers.ALTERNATIVES)


@pytest.mark.parametrize("name", escwrappers.STOCK_WORKS)
def test_stock_wrapper_runs_on_escgrid(name: str) -> None:
    _play(STOCK[name](make("lvl_12", render_mode="rgb_array"), **REQUIRED.get(name, {})))


def _stock_failure(name: str) -> BaseException:
    """What the stock wrapper does on EscGridEnv once the refusal is out of the way: the reason
    the refusal and the variant exist (patched on the one wrapper object, MiniGrid untouched)."""
    env = make("lvl_12", render_mode="rgb_array")
    wrapper = STOCK[name].__new__(STOCK[name])
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(EscGridEnv, "observation_space", property(lambda e: e._observation_space))
        patch.setattr(EscGridEnv, "reset", MiniGridEnv.reset)
        STOCK[name].__init__(wrapper, env)
        with pytest.raises((IndexError, KeyError, AssertionError)) as failed:
            _play(wrapper)
    return failed.value


@pytest.mark.parametrize("name", sorted(escwrappers.ALTERNATIVES))
def test_stock_wrapper_refuses_escgrid_naming_the_variant_that_works(name: str) -> None:
    for env in (make("lvl_12", render_mode="rgb_array"), gymnasium.make("EscGrid-lvl_12-v0")):
        with pytest.raises(escwrappers.IncompatibleWrapper) as refused:
            STOCK[name](env)
        message = str(refused.value)
        assert f"minigrid.wrappers.{name} cannot wrap EscGridEnv" in message
        assert f"from escagent.env.wrappers import {name}" in message
        assert escwrappers.WHY[name] in message
    _stock_failure(name)  # without the refusal, its own error (or an observation off its space)
    variant = escwrappers.alternative(STOCK[name])
    assert variant is not None and variant.__name__ == name
    _play(variant(make("lvl_12", render_mode="rgb_array")))
    _play(variant(gymnasium.make("EscGrid-lvl_12-v0")))


@pytest.mark.parametrize("name", sorted(escwrappers.ALTERNATIVES))
def test_stock_wrapper_behind_another_wrapper_refuses_at_reset(name: str) -> None:
    env = STOCK[name](wrappers.ViewSizeWrapper(make("lvl_12"), agent_view_size=5))
    with pytest.raises(escwrappers.IncompatibleWrapper, match=f"escagent.env.wrappers.{name}"):
        env.reset(seed=0)
    variant = escwrappers.alternative(name)
    assert variant is not None
    if name == "OneHotPartialObsWrapper":  # encodes the 5x5 view it is given
        _play(variant(wrappers.ViewSizeWrapper(make("lvl_12"), agent_view_size=5)))


def test_one_hot_variant_decodes_back_to_the_observation() -> None:
    env = escwrappers.OneHotPartialObsWrapper(make("lvl_12"))
    plain = make("lvl_12")
    image = env.reset(seed=0)[0]["image"]
    codes = plain.reset(seed=0)[0]["image"]
    types, colours = len(OBJECT_TO_IDX), len(COLOR_TO_IDX)
    assert image.shape[-1] == types + colours + 3
    assert (image.sum(axis=-1) == 3).all()  # one type, one colour, one state per cell
    assert (image[..., :types].argmax(-1) == codes[..., 0]).all()
    assert (image[..., types : types + colours].argmax(-1) == codes[..., 1]).all()
    assert (image[..., types + colours :].argmax(-1) == codes[..., 2]).all()
    assert image[..., OBJECT_TO_IDX["crate"]].any()  # lvl_12's own objects are encoded


def test_symbolic_variant_names_escgrid_types_and_matches_stock_on_stock_envs() -> None:
    env = escwrappers.SymbolicObsWrapper(make("lvl_12"))
    image = env.reset(seed=0)[0]["image"]
    level = make("lvl_12").level
    x, y = level.start
    assert tuple(image[x, y]) == (x, y, OBJECT_TO_IDX["agent"])
    assert OBJECT_TO_IDX["crate"] in image[..., 2]
    ours = escwrappers.SymbolicObsWrapper(gymnasium.make("MiniGrid-DoorKey-6x6-v0"))
    theirs = wrappers.SymbolicObsWrapper(gymnasium.make("MiniGrid-DoorKey-6x6-v0"))
    assert (ours.reset(seed=3)[0]["image"] == theirs.reset(seed=3)[0]["image"]).all()


def test_rgb_partial_variant_is_the_agents_view() -> None:
    env = escwrappers.RGBImgPartialObsWrapper(make("lvl_12"), tile_size=8)
    image = env.reset(seed=0)[0]["image"]
    assert image.shape == (7 * 8, 7 * 8, 3)
    assert (image == env.unwrapped.get_frame(tile_size=8, agent_pov=True)).all()


def test_ansi_render_mode_is_the_letter_grid_with_the_agent() -> None:
    env = gymnasium.make("EscGrid-lvl_1-v0", render_mode="ansi")
    env.reset(seed=0)
    first = env.render()
    assert isinstance(first, str) and first.endswith("\n")
    rows = first.rstrip("\n").split("\n")
    assert len(rows) == 22 and rows[8][5] == ">" and rows[8][19] == "g"
    env.step(1)  # turn right: now facing down
    assert env.render().split("\n")[8][5] == "v"
    assert "ansi" in env.metadata["render_modes"]
