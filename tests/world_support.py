"""Helpers shared by the tests of gpdsl.world (not a test module)."""

from __future__ import annotations

import os

from gpdsl import check, parse
from gpdsl.syntax import ast as A
from gpdsl.world.build import World, build

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CREATURES = os.path.join(ROOT, "creatures")
EXAMPLES = ("figure61", "walker", "crank")


def module(source: str) -> A.Module:
    return check(parse(source, filename="<test>"))


def creature(source: str) -> A.Creature:
    found = module(source).creatures
    assert found
    return found[0]


def world(source: str) -> World:
    return build(creature(source))


def step(w: World, seconds: float) -> None:
    for _ in range(round(seconds / w.dt)):
        w.space.step(w.dt)


def example(name: str) -> A.Module:
    from gpdsl import load

    return check(load(os.path.join(CREATURES, f"{name}.gp")))
