"""Holistic actions as stochastic grammars over sub-action primitives.

A grammar is a tree of :class:`Seq` (in order), :class:`Opt` (present with probability ``p``),
:class:`Rep` (``lo..hi`` repeats), :class:`Alt` (one of) and :class:`Perm` (all children, shuffled);
leaves are primitive names (:data:`sasi_zoo.data.synthetic.primitives.PRIMITIVES`).

Design (documented in ``docs/synthetic_benchmark.md``):

* groups of holistic actions share their first sub-actions (``walk`` starts eight actions, ``pick_up``
  three, ``stretch`` three, ``look_around`` four, ``sit_down`` three, ``raise_right_arm``, ``crouch_down``
  and ``lie_down`` two each), and a quarter of all composite sequences open with an idle ``stand``, so that
  the first quarter of a sequence is often ambiguous;
* order twins: ``fetch_object``/``put_object_away`` (``pick_up`` and ``put_down`` are exact time mirrors)
  and ``greet_friend``/``hail_taxi`` have the same distribution of primitives in different orders, so
  order-free (pooled) motion statistics cannot separate them while the sub-action sequence can;
* the full sub-action sequence nearly determines the action, but some actions differ only by
  kinematically close sub-actions (``pick_up``/``put_down``, ``drink``/``eat``/``phone_call``) or by order;
* four actions are a single primitive (``frame_ann: null`` in the JSON, as BABEL does for one-action
  sequences).

Class frequencies are long-tailed: a Zipf law (exponent 0.8) over the fixed rank order :data:`RANK_ORDER`
(:data:`CLASS_WEIGHTS`), independent of the generator seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class Node:
    def expand(self, rng: np.random.Generator) -> list[str]:
        raise NotImplementedError

    def leaves(self) -> set[str]:
        raise NotImplementedError

    def first(self) -> set[str]:
        """Primitives that can open this grammar (empty string when it may be empty)."""
        raise NotImplementedError

    def describe(self) -> str:
        """The grammar as text: ``a b`` sequence, ``[a]`` optional, ``a{1,2}`` repeat, ``(a | b)`` one of,
        ``{a & b}`` all in random order."""
        raise NotImplementedError


def _node(x: Node | str) -> Node:
    return Leaf(x) if isinstance(x, str) else x


@dataclass(frozen=True)
class Leaf(Node):
    name: str

    def expand(self, rng: np.random.Generator) -> list[str]:
        return [self.name]

    def leaves(self) -> set[str]:
        return {self.name}

    def first(self) -> set[str]:
        return {self.name}

    def describe(self) -> str:
        return self.name


class Seq(Node):
    def __init__(self, *items: Node | str) -> None:
        self.items = tuple(_node(i) for i in items)

    def expand(self, rng: np.random.Generator) -> list[str]:
        return [p for i in self.items for p in i.expand(rng)]

    def leaves(self) -> set[str]:
        return set().union(*(i.leaves() for i in self.items))

    def first(self) -> set[str]:
        out: set[str] = set()
        for i in self.items:
            f = i.first()
            out |= f - {""}
            if "" not in f:
                return out
        return out | {""}

    def describe(self) -> str:
        return " ".join(i.describe() for i in self.items)


class Opt(Node):
    def __init__(self, item: Node | str, p: float = 0.5) -> None:
        self.item, self.p = _node(item), p

    def expand(self, rng: np.random.Generator) -> list[str]:
        return self.item.expand(rng) if rng.random() < self.p else []

    def leaves(self) -> set[str]:
        return self.item.leaves()

    def first(self) -> set[str]:
        return self.item.first() | {""}

    def describe(self) -> str:
        return f"[{self.item.describe()}]"


class Rep(Node):
    def __init__(self, item: Node | str, lo: int, hi: int) -> None:
        self.item, self.lo, self.hi = _node(item), lo, hi

    def expand(self, rng: np.random.Generator) -> list[str]:
        return [p for _ in range(int(rng.integers(self.lo, self.hi + 1))) for p in self.item.expand(rng)]

    def leaves(self) -> set[str]:
        return self.item.leaves()

    def first(self) -> set[str]:
        return self.item.first() | ({""} if self.lo == 0 else set())

    def describe(self) -> str:
        inner = self.item.describe()
        return f"({inner}){{{self.lo},{self.hi}}}" if " " in inner else f"{inner}{{{self.lo},{self.hi}}}"


class Alt(Node):
    def __init__(self, *items: Node | str) -> None:
        self.items = tuple(_node(i) for i in items)

    def expand(self, rng: np.random.Generator) -> list[str]:
        return self.items[int(rng.integers(len(self.items)))].expand(rng)

    def leaves(self) -> set[str]:
        return set().union(*(i.leaves() for i in self.items))

    def first(self) -> set[str]:
        return set().union(*(i.first() for i in self.items))

    def describe(self) -> str:
        return "(" + " | ".join(i.describe() for i in self.items) + ")"


class Perm(Seq):
    def expand(self, rng: np.random.Generator) -> list[str]:
        return [p for k in rng.permutation(len(self.items)) for p in self.items[k].expand(rng)]

    def first(self) -> set[str]:
        return set().union(*(i.first() for i in self.items))

    def describe(self) -> str:
        return "{" + " & ".join(i.describe() for i in self.items) + "}"


@dataclass(frozen=True)
class HolisticAction:
    """One holistic class: its identifier, grammar, and whether it is a single-primitive sequence."""

    name: str
    grammar: Node
    single: bool = False


TURN = Alt("turn_left", "turn_right")
SIDE = Alt("side_step_left", "side_step_right")
EXERCISES = Perm(
    "arm_circles", "twist_torso", Opt("side_bend", 0.5), Opt(Alt("raise_left_arm", "hands_on_hips"), 0.4)
)
H = HolisticAction
ACTIONS: tuple[HolisticAction, ...] = (
    # walk first
    H("fetch_object", Seq("walk", "pick_up", TURN, "walk")),
    H("put_object_away", Seq("walk", "put_down", TURN, "walk")),  # twin of fetch_object
    H("sit_on_chair", Seq("walk", TURN, "sit_down", Opt("sit_still", 0.6))),
    H("greet_friend", Seq("walk", Opt("stand", 0.5), "wave")),
    H("kick_ball", Seq("walk", Opt("stand", 0.3), "kick", Opt(Alt("raise_both_arms", "clap"), 0.5))),
    H("go_jogging", Seq("walk", Rep("run", 1, 2), Opt("walk", 0.5))),
    H("open_door", Seq("walk", "pull", Opt(SIDE, 0.5), "walk")),
    H("clean_table", Seq("walk", "wipe", Opt("bend_forward", 0.4), "wipe", Opt("walk", 0.4))),
    # pick up first
    H("throw_ball", Seq("pick_up", Opt("look_around", 0.4), "throw", Opt("point", 0.3))),
    H("tidy_up", Rep(Seq("pick_up", Alt("walk", "side_step_left", "side_step_right"), "put_down"), 1, 2)),
    H(
        "drink_water",
        Seq(Alt("pick_up", "pick_up", "reach_forward"), Rep("drink", 1, 2), Opt("put_down", 0.6)),
    ),
    # crouch first
    H("carry_box", Seq("crouch_down", "rise", "walk", Opt(TURN, 0.5), "crouch_down", "rise")),
    H(
        "hide",
        Seq("crouch_down", "look_around", Opt("point", 0.4), "rise", Alt("walk_backward", *SIDE.items)),
    ),
    # sit first
    H("eat_meal", Seq("sit_down", Rep("eat", 1, 2), Opt("drink", 0.5), "stand_up")),
    H(
        "work_at_desk",
        Seq("sit_down", "type", Opt(Alt("scratch_head", "check_watch"), 0.6), "type", "stand_up"),
    ),
    H(
        "relax_on_sofa",
        Seq("sit_down", "sit_still", Opt("raise_both_arms", 0.5), Opt("fold_arms", 0.5), "sit_still"),
    ),
    # look around first
    H("search_for_something", Seq("look_around", "walk", "bend_forward", Opt("look_around", 0.5))),
    H(
        "wait_for_bus",
        Seq(
            "look_around",
            "check_watch",
            Opt("fold_arms", 0.5),
            Opt("shake_head", 0.3),
            Opt("check_watch", 0.5),
        ),
    ),
    H("call_for_help", Seq("look_around", "wave_both", Opt("jump", 0.5), Opt("wave_both", 0.4))),
    H("phone_call", Seq(Opt("look_around", 0.4), "phone_call", Opt("nod", 0.5), Opt("walk", 0.4))),
    # stretch first
    H("warm_up", Seq("stretch", EXERCISES)),
    H("do_squats", Seq("stretch", Rep("squat", 2, 4))),
    H("do_jumping_jacks", Seq("stretch", Rep("jumping_jack", 1, 3), Opt("march", 0.4))),
    # raise right arm first
    H("ask_question", Seq("raise_right_arm", Opt("scratch_head", 0.4), "nod")),
    H("hail_taxi", Seq("wave", Opt("stand", 0.5), "walk")),  # order twin of greet_friend
    H("give_directions", Seq("raise_right_arm", "point", TURN, "point")),
    # lie down first
    H("take_nap", Seq("lie_down", Rep("lie_still", 1, 2), "get_up")),
    H("do_situps", Seq("lie_down", Rep("sit_up", 1, 3), Opt("lie_still", 0.3), "get_up")),
    # distinctive openings
    H("shadow_boxing", Seq(Rep("punch", 1, 2), Opt("kick", 0.6), Rep("punch", 1, 2), Opt(SIDE, 0.4))),
    H("push_cart", Seq("push", "walk", "push", Opt("walk", 0.5))),
    H("salute_flag", Seq("salute", Opt("bow", 0.5), Opt("salute", 0.3))),
    H("play_hopscotch", Seq(Rep(Seq("hop", "jump_forward"), 1, 2), Opt(TURN, 0.5))),
    # single-primitive sequences (frame_ann null)
    H("walk", Leaf("walk"), single=True),
    H("run", Leaf("run"), single=True),
    H("wave", Leaf("wave"), single=True),
    H("stand", Leaf("stand"), single=True),
)
STAND_PREFIX_P = 0.25  # probability that a composite sequence opens with an idle "stand"
ZIPF_EXPONENT = 0.8
# Frequency rank (most frequent first), fixed by design and independent of the seed: everyday activities
# built on locomotion and idling at the head as in BABEL (whose category index starts "walk", "stand",
# "hand movements", "turn", ...), exercise and rare activities in the tail; the four single-primitive
# classes make up about 14 % of the sequences.
RANK_ORDER: tuple[str, ...] = (
    "fetch_object", "sit_on_chair", "walk", "put_object_away", "greet_friend", "tidy_up", "open_door",
    "stand", "drink_water", "phone_call", "search_for_something", "carry_box", "eat_meal", "wave",
    "work_at_desk", "throw_ball", "wait_for_bus", "run", "go_jogging", "clean_table", "hail_taxi",
    "give_directions", "relax_on_sofa", "kick_ball", "ask_question", "warm_up", "push_cart",
    "take_nap",
    "do_squats", "call_for_help", "do_jumping_jacks", "hide", "shadow_boxing", "salute_flag", "do_situps",
    "play_hopscotch",
)  # fmt: skip


def _class_weights() -> np.ndarray:
    rank = {name: k for k, name in enumerate(RANK_ORDER)}
    w = np.array([(rank[a.name] + 1.0) ** -ZIPF_EXPONENT for a in ACTIONS])
    return w / w.sum()


CLASS_WEIGHTS: np.ndarray = _class_weights()


def expand_action(action: HolisticAction, rng: np.random.Generator) -> list[str]:
    """One sub-action chain of ``action`` (with the optional idle ``stand`` opening)."""
    chain = action.grammar.expand(rng)
    if not action.single and rng.random() < STAND_PREFIX_P:
        chain = ["stand", *chain]
    return chain
