"""Label texts: raw-label paraphrases per primitive and per holistic action, BABEL-style processing.

BABEL's annotators typed free text (``raw_label``), which BABEL lightly processed (``proc_label``: lower
case, lemmatised verbs, e.g. "hopping left" -> "hop left") and mapped to categories (``act_cat``, a list).
Here each primitive and each holistic action has several paraphrases; the first is the canonical one
and the most frequent (paraphrase ``k`` is drawn with weight ``1 / (k + 1)``). :func:`process_label`
is the light processing, so several raw labels share a ``proc_label`` while others stay distinct
paraphrases ("walk forward", "walk straight ahead") that only Sentence-BERT label merging can join.
"""

from __future__ import annotations

import re

import numpy as np

# primitive -> (act_cat, raw paraphrases; the first is canonical)
SUB_LABELS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "walk": (("walk",), ("walk", "walking", "walks", "walk straight", "walking along")),
    "walk_backward": (
        ("walk", "backwards movement"),
        ("walk backwards", "walking backwards", "walks backwards", "step back", "back up"),
    ),
    "run": (("run",), ("run", "running", "runs", "run fast", "sprint")),
    "march": (("march",), ("march in place", "marching in place", "marches in place", "march on the spot")),
    "side_step_left": (
        ("side to side movement", "step"),
        (
            "side step left",
            "side stepping left",
            "side steps left",
            "sidestep to the left",
            "step sideways to the left",
        ),
    ),
    "side_step_right": (
        ("side to side movement", "step"),
        (
            "side step right",
            "side stepping right",
            "side steps right",
            "sidestep to the right",
            "step sideways to the right",
        ),
    ),
    "turn_left": (("turn",), ("turn left", "turning left", "turns left", "turn to the left", "rotate left")),
    "turn_right": (
        ("turn",),
        ("turn right", "turning right", "turns right", "turn to the right", "rotate right"),
    ),
    "jump": (("jump",), ("jump", "jumping", "jumps", "jump up", "jump in place")),
    "jump_forward": (
        ("jump", "forward movement"),
        ("leap forward", "leaping forward", "leaps forward", "leap ahead", "bound forward"),
    ),
    "hop": (("hop",), ("hop on one foot", "hopping on one foot", "hops on one foot", "hop on one leg")),
    "kick": (("kick",), ("kick", "kicking", "kicks", "kick with the right leg", "kick forward")),
    "jumping_jack": (
        ("jumping jacks", "exercise/training"),
        ("jumping jacks", "doing jumping jacks", "does jumping jacks", "do a jumping jack", "star jumps"),
    ),
    "sit_down": (("sit",), ("sit down", "sitting down", "sits down", "take a seat")),
    "stand_up": (
        ("stand up",),
        (
            "stand up from the chair",
            "standing up from the chair",
            "stands up from the chair",
            "get up from the chair",
            "rise from the chair",
        ),
    ),
    "crouch_down": (("crouch",), ("crouch down", "crouching down", "crouches down", "crouch", "duck down")),
    "rise": (("stand up",), ("straighten up", "straightening up", "straightens up", "rise up")),
    "lie_down": (("lie",), ("lie down", "lying down", "lies down", "lie down on the floor", "lay down")),
    "get_up": (
        ("get up",),
        ("get up", "getting up", "gets up", "get up from the floor", "get up off the ground"),
    ),
    "sit_up": (
        ("sit up", "exercise/training"),
        ("do sit-ups", "doing sit-ups", "does sit-ups", "sit-ups", "crunches"),
    ),
    "squat": (("squat", "exercise/training"), ("squat", "squatting", "squats", "do a squat", "knee bend")),
    "stand": (("stand",), ("stand", "standing", "stands", "stand still", "standing still")),
    "sit_still": (
        ("sit",),
        ("stay seated", "staying seated", "stays seated", "remain seated", "sit quietly"),
    ),
    "lie_still": (("lie",), ("lie still", "lying still", "lies still", "lie quietly", "rest on the back")),
    "raise_left_arm": (
        ("raise arms", "arm movements"),
        ("raise left arm", "raising left arm", "raises left arm", "raise the left arm", "lift left arm"),
    ),
    "raise_right_arm": (
        ("raise arms", "arm movements"),
        ("raise right arm", "raising right arm", "raises right arm", "raise the right arm", "lift right arm"),
    ),
    "raise_both_arms": (
        ("raise arms", "arm movements"),
        ("raise both arms", "raising both arms", "raises both arms", "lift both arms", "raise both hands"),
    ),
    "wave": (("wave", "gesture"), ("wave", "waving", "waves", "wave hand", "waving hello")),
    "wave_both": (
        ("wave", "gesture"),
        (
            "wave both arms",
            "waving both arms",
            "waves both arms",
            "wave arms above head",
            "wave both hands overhead",
        ),
    ),
    "clap": (("clap",), ("clap", "clapping", "claps", "clap hands", "applaud")),
    "punch": (("punch", "fight"), ("punch", "punching", "punches", "throw punches", "punch forward")),
    "throw": (("throw",), ("throw", "throwing", "throws", "throw something", "toss")),
    "drink": (("drink",), ("drink", "drinking", "drinks", "drink from a bottle", "take a sip")),
    "eat": (("eat",), ("eat", "eating", "eats", "eat food", "eat with hand")),
    "phone_call": (
        ("communicate (vocalise)", "hand movements"),
        (
            "talk on the phone",
            "talking on the phone",
            "talks on the phone",
            "talk on a phone",
            "hold phone to ear",
        ),
    ),
    "scratch_head": (
        ("scratch", "touch body part"),
        ("scratch head", "scratching head", "scratches head", "scratch the head", "scratch his head"),
    ),
    "salute": (("salute", "gesture"), ("salute", "saluting", "salutes", "military salute")),
    "check_watch": (
        ("look", "hand movements"),
        ("check watch", "checking watch", "checks watch", "check the watch", "look at wrist watch"),
    ),
    "look_around": (("look",), ("look around", "looking around", "looks around", "glance around")),
    "nod": (("nod", "head movements"), ("nod", "nodding", "nods", "nod head", "nods yes")),
    "shake_head": (
        ("shake", "head movements"),
        ("shake head", "shaking head", "shakes head", "shake the head no"),
    ),
    "reach_forward": (
        ("reach",),
        ("reach forward", "reaching forward", "reaches forward", "reach out", "reach for something"),
    ),
    "push": (("push",), ("push", "pushing", "pushes", "push forward", "push something")),
    "pull": (("pull",), ("pull", "pulling", "pulls", "pull something", "pull back")),
    "point": (("point", "gesture"), ("point", "pointing", "points", "point forward", "point with finger")),
    "stretch": (("stretch",), ("stretch", "stretching", "stretches", "stretch upwards", "stretch arms up")),
    "arm_circles": (
        ("arm movements", "exercise/training"),
        ("arm circles", "doing arm circles", "does arm circles", "circle arms", "rotate arms in circles"),
    ),
    "twist_torso": (
        ("twist", "exercise/training"),
        ("twist torso", "twisting torso", "twists torso", "twist the torso", "twist upper body"),
    ),
    "side_bend": (
        ("bend", "exercise/training"),
        ("lean to the side", "leaning to the side", "leans to the side", "tilt sideways", "lean sideways"),
    ),
    "fold_arms": (
        ("cross arms",),
        ("cross arms", "crossing arms", "crosses arms", "arms crossed", "fold arms"),
    ),
    "hands_on_hips": (
        ("hands on hips",),
        ("hands on hips", "placing hands on hips", "places hands on hips", "put hands on hips"),
    ),
    "type": (
        ("type", "hand movements"),
        ("type", "typing", "types", "type on keyboard", "type on a computer"),
    ),
    "wipe": (("wipe", "clean something"), ("wipe", "wiping", "wipes", "wipe a surface", "wipe the table")),
    "bow": (("bow",), ("bow", "bowing", "bows", "take a bow")),
    "bend_forward": (("bend",), ("bend over", "bending over", "bends over", "bend forward", "bend down low")),
    "pick_up": (
        ("pick up", "take/pick something up"),
        ("pick up", "picking up", "picks up", "pick up an object", "pick something up"),
    ),
    "put_down": (
        ("place something", "put down"),
        ("put down", "putting down", "puts down", "put an object down", "set down"),
    ),
}
TRANSITION = "transition"

# holistic action -> (act_cat, raw paraphrases; the first is canonical)
SEQ_LABELS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "fetch_object": (
        ("fetch", "interact with objects"),
        ("fetch an object", "fetching an object", "fetches an object"),
    ),
    "put_object_away": (
        ("put away", "interact with objects"),
        ("put an object away", "putting an object away", "puts an object away"),
    ),
    "sit_on_chair": (("sit",), ("sit on a chair", "sitting down on a chair", "sits on a chair")),
    "greet_friend": (
        ("greet", "social interaction"),
        ("greet a friend", "greeting a friend", "greets a friend"),
    ),
    "kick_ball": (("kick", "sports"), ("kick a ball", "kicking a ball", "kicks the ball")),
    "go_jogging": (("jog", "run", "exercise/training"), ("go jogging", "going for a jog", "goes jogging")),
    "open_door": (("open something",), ("open a door", "opening a door", "opens the door")),
    "clean_table": (("clean something",), ("clean a table", "cleaning the table", "cleans a table")),
    "throw_ball": (("throw", "sports"), ("throw a ball", "throwing a ball", "throws a ball")),
    "tidy_up": (("tidy up", "interact with objects"), ("tidy up", "tidying up", "tidies up")),
    "drink_water": (("drink",), ("drink water", "drinking water", "drinks some water")),
    "carry_box": (("carry something",), ("carry a box", "carrying a box", "carries a box")),
    "hide": (("hide",), ("hide", "hiding", "hides")),
    "eat_meal": (("eat",), ("eat a meal", "eating a meal", "eats a meal")),
    "work_at_desk": (
        ("work", "hand movements"),
        ("work at a desk", "working at a desk", "works at the desk"),
    ),
    "relax_on_sofa": (("relax", "sit"), ("relax on a sofa", "relaxing on the sofa", "relaxes on a couch")),
    "search_for_something": (
        ("search",),
        ("search for something", "searching for something", "searches for something"),
    ),
    "wait_for_bus": (("wait",), ("wait for a bus", "waiting for the bus", "waits for a bus")),
    "call_for_help": (("call for help", "gesture"), ("call for help", "calling for help", "calls for help")),
    "phone_call": (
        ("communicate (vocalise)",),
        ("make a phone call", "making a phone call", "makes a phone call"),
    ),
    "warm_up": (("warm up", "exercise/training"), ("warm up", "warming up", "warms up")),
    "do_squats": (("squat", "exercise/training"), ("do squats", "doing squats", "does squats")),
    "do_jumping_jacks": (
        ("jumping jacks", "exercise/training"),
        ("do jumping jacks", "doing jumping jacks", "does jumping jacks"),
    ),
    "ask_question": (("raise hand", "gesture"), ("ask a question", "asking a question", "asks a question")),
    "hail_taxi": (("hail", "gesture"), ("hail a taxi", "hailing a taxi", "hails a taxi")),
    "give_directions": (("point", "gesture"), ("give directions", "giving directions", "gives directions")),
    "take_nap": (("lie", "sleep"), ("take a nap", "taking a nap", "takes a nap")),
    "do_situps": (("sit up", "exercise/training"), ("do sit ups", "doing sit-ups", "does sit ups")),
    "shadow_boxing": (("punch", "fight"), ("shadow boxing", "doing shadow boxing", "shadow-boxing")),
    "push_cart": (("push",), ("push a cart", "pushing a cart", "pushes a cart")),
    "salute_flag": (("salute", "gesture"), ("salute the flag", "saluting the flag", "salutes a flag")),
    "play_hopscotch": (("hop", "play"), ("play hopscotch", "playing hopscotch", "plays hopscotch")),
    "walk": (SUB_LABELS["walk"][0], SUB_LABELS["walk"][1][:3]),
    "run": (SUB_LABELS["run"][0], SUB_LABELS["run"][1][:3]),
    "wave": (SUB_LABELS["wave"][0], SUB_LABELS["wave"][1][:3]),
    "stand": (SUB_LABELS["stand"][0], SUB_LABELS["stand"][1][:3]),
}

# Verb forms that the light processing maps back to the base form.
_DOUBLING = {"sit", "run", "hop", "jog", "step", "sidestep", "nod", "clap", "get", "put", "stop", "swim"}
_VERBS = (
    "walk",
    "step",
    "run",
    "jog",
    "march",
    "sidestep",
    "turn",
    "rotate",
    "jump",
    "leap",
    "hop",
    "kick",
    "do",
    "sit",
    "stand",
    "crouch",
    "squat",
    "rise",
    "lie",
    "get",
    "rest",
    "remain",
    "raise",
    "lift",
    "wave",
    "clap",
    "punch",
    "throw",
    "drink",
    "eat",
    "talk",
    "hold",
    "scratch",
    "salute",
    "check",
    "look",
    "glance",
    "nod",
    "shake",
    "reach",
    "push",
    "pull",
    "point",
    "stretch",
    "circle",
    "twist",
    "bend",
    "lean",
    "cross",
    "fold",
    "place",
    "put",
    "type",
    "wipe",
    "bow",
    "pick",
    "take",
    "fetch",
    "go",
    "greet",
    "open",
    "clean",
    "tidy",
    "carry",
    "hide",
    "work",
    "relax",
    "search",
    "wait",
    "call",
    "make",
    "ask",
    "hail",
    "give",
    "play",
    "straighten",
    "stay",
    "bound",
)
_IRREGULAR = {
    "lying": "lie",
    "lies": "lie",
    "lay": "lie",
    "does": "do",
    "goes": "go",
    "tidies": "tidy",
    "carries": "carry",
    "rises": "rise",
    "leaps": "leap",
    "making": "make",
    "giving": "give",
    "taking": "take",
    "placing": "place",
}


def _inflections(base: str) -> set[str]:
    if base in _DOUBLING:
        ing = base + base[-1] + "ing"
    elif base.endswith("e") and not base.endswith("ee"):
        ing = base[:-1] + "ing"
    else:
        ing = base + "ing"
    s = base + "es" if base.endswith(("sh", "ch", "s", "x")) else base + "s"
    return {ing, s}


LEMMAS: dict[str, str] = {form: v for v in _VERBS for form in _inflections(v)} | _IRREGULAR


def process_label(raw: str) -> str:
    """BABEL-style light processing: lower case, no punctuation, verbs lemmatised word by word."""
    words = re.sub(r"[^a-z0-9\- ]+", " ", raw.lower()).split()
    return " ".join(LEMMAS.get(w, w) for w in words)


def sample_raw(paraphrases: tuple[str, ...], rng: np.random.Generator) -> str:
    """One paraphrase, the canonical first one most often (weights ``1 / (k + 1)``)."""
    w = 1.0 / np.arange(1, len(paraphrases) + 1)
    return paraphrases[int(rng.choice(len(paraphrases), p=w / w.sum()))]


def text_classes() -> dict[str, dict[str, str]]:
    """The canonical class of every ``proc_label`` the generator writes, per vocabulary:
    ``{"actions": {text: holistic action}, "sub_actions": {text: primitive}}`` (ground truth for measuring
    label merging; it is not written into the data)."""
    return {
        level: {process_label(raw): name for name, (_, paras) in table.items() for raw in paras}
        for level, table in (("actions", SEQ_LABELS), ("sub_actions", SUB_LABELS))
    }
