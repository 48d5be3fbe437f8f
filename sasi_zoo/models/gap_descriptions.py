"""Per-class body-part descriptions and synonyms for GAP's text prompts, for the zoo's label sets.

GAP (Xiang et al., "Generative Action Description Prompts for Skeleton-based Action Recognition", ICCV
2023; github.com/MartinXM/GAP, ``text/pasta_openai_t01.txt`` and ``text/synonym_openai_t01.txt``) gives
every NTU class a GPT-3-generated line ``name;head;hand;arm;hip;leg;foot`` and about ten synonyms. No
language model is reachable here and GAP ships no text for BABEL, so the descriptions below were
**written by hand** for this zoo (December 2026), one short clause per body part, in GAP's style
("head tilts forward; hand reaches down; ..."), from what the action does kinematically:

* every holistic action of the synthetic benchmark (``sasi_zoo.data.synthetic``; its grammar of
  sub-actions was read to describe each part: e.g. ``fetch_object`` = walk, pick up, turn, walk), with
  the benchmark's raw-label paraphrases, act_cat names and the group names that Sentence-BERT label
  merging produced on the generated data as synonyms;
* the BABEL action categories (``act_cat``) we could reproduce from the category index ordered by
  frequency (``shared/research/fact_babel.md`` C.3: "walk", "stand", "hand movements", "turn", ...): 60
  entries, not guaranteed to be exactly BABEL-60's set and order.

GAP's hand and arm fields are merged into one ``hands`` field and leg and foot into one ``legs`` field
(``name; head; hands/arms; hip; legs/feet``); the part prompts join them exactly where GAP joins its two
fields (``part_prompts``).

Matching (``describe``): a class text of ``label_maps["actions"]`` is normalised as BABEL's
``proc_label`` (lower case, punctuation dropped, verbs lemmatised: ``sasi_zoo.data.synthetic.labels.
process_label``), hyphens become spaces and articles (a, an, the) are dropped; it is looked up among the
normalised names and synonyms of the entries. The prompts use the class's own text as ``name``.

**Template fallback** for a class without a hand-written entry (documented in ``docs/gap.md``): the
global synonyms are the class text alone, and each part reads
``"the head moves as a person does {name}"``, ``"the hands and arms move as ..."``,
``"the hip moves as ..."``, ``"the legs and feet move as ..."``; ``describe(..., fallback=False)``
raises instead, ``coverage`` lists which classes use the template.
"""

from __future__ import annotations

from dataclasses import dataclass

from sasi_zoo.data.synthetic.labels import process_label

NUM_PART_TYPES = 4  # head, hands, hip, legs (the global type j = 0 is the synonym pool)
PART_NAMES = ("head", "hands", "hip", "legs")
_ARTICLES = {"a", "an", "the"}


@dataclass(frozen=True)
class PartDescription:
    """What each body part does in one action, and other names of the action."""

    name: str
    head: str
    hands: str
    hip: str
    legs: str
    synonyms: tuple[str, ...] = ()

    def as_list(self) -> list[str]:
        """``[name, head, hands, hip, legs, *synonyms]``: the JSON-able form ``gap_ctrgcn`` accepts."""
        return [self.name, self.head, self.hands, self.hip, self.legs, *self.synonyms]

    @classmethod
    def from_list(cls, fields: list[str]) -> PartDescription:
        if len(fields) < 5 or not all(isinstance(f, str) and f.strip() for f in fields[:5]):
            raise ValueError(
                "a GAP class description is [name, head, hands/arms, hip, legs/feet, *synonyms] with five "
                f"non-empty texts first, got {fields!r}"
            )
        return cls(*(f.strip() for f in fields[:5]), synonyms=tuple(s.strip() for s in fields[5:]))


def global_prompts(desc: PartDescription) -> list[str]:
    """GAP's global texts (type 0): the name and its synonyms, one drawn at random per sample and step
    (``text_prompt_openai_random``); duplicates removed, order kept."""
    return list(dict.fromkeys([desc.name, *desc.synonyms]))


def part_prompts(desc: PartDescription) -> list[str]:
    """GAP's part texts (types 1-4, ``text_prompt_openai_pasta_pool_4part``): ``"name,head"``,
    ``"name hands"``, ``"name,hip"``, ``"name,legs"``.

    Upstream joins the name and the hand field without a separator (``pasta[0] + ','.join(pasta[2:4])``)
    and its fields begin with the space that followed ``;``, so its prompt reads ``"name hand ..."``; our
    fields carry no leading space, so the space is written here."""
    name = desc.name
    return [f"{name},{desc.head}", f"{name} {desc.hands}", f"{name},{desc.hip}", f"{name},{desc.legs}"]


def template_description(name: str) -> PartDescription:
    """The documented fallback for a class without a hand-written entry."""
    return PartDescription(
        name=name,
        head=f"the head moves as a person does {name}",
        hands=f"the hands and arms move as a person does {name}",
        hip=f"the hip moves as a person does {name}",
        legs=f"the legs and feet move as a person does {name}",
    )


def match_key(text: str) -> str:
    """The normalised form names and synonyms are matched on (see the module docstring)."""
    words = process_label(text.replace("-", " ").replace("/", " ")).split()
    return " ".join(w for w in words if w not in _ARTICLES)


def _d(name: str, head: str, hands: str, hip: str, legs: str, *synonyms: str) -> PartDescription:
    return PartDescription(name, head, hands, hip, legs, tuple(synonyms))


# --- the synthetic benchmark's holistic actions (sasi_zoo/data/synthetic/grammar.py ACTIONS) -------------
# fmt: off
SYNTHETIC: dict[str, PartDescription] = {
    "fetch_object": _d(
        "fetch an object", "head looks down at the object, then ahead",
        "hand reaches down and grasps the object, arm lifts it to the chest", "hip bends forward, then turns",
        "legs walk to the object, knees bend, then walk back", "fetch", "fetching an object",
        "fetches an object", "get an object", "go and get something", "retrieve an item",
    ),
    "put_object_away": _d(
        "put an object away", "head looks down at the place for the object",
        "hand holds the object, arm lowers it and lets go", "hip bends forward and turns away",
        "legs walk, knees bend, then turn and walk on", "put away", "putting an object away",
        "puts an object away", "put an item away", "store an object", "place something away",
    ),
    "sit_on_chair": _d(
        "sit on a chair", "head stays level and looks ahead", "arms swing, then rest on the thighs",
        "hip turns, then lowers onto the seat", "legs walk, turn and bend at the knees to sit",
        "sitting down on a chair", "sits on a chair", "take a seat on a chair", "sit down on a chair",
    ),
    "greet_friend": _d(
        "greet a friend", "head looks at the friend",
        "hand raises and waves, arm swings side to side", "hip stays upright",
        "legs walk up to the friend and stop", "greet", "greeting a friend", "greets a friend",
        "say hello to a friend", "welcome someone",
    ),
    "kick_ball": _d(
        "kick a ball", "head looks down at the ball", "arms swing out for balance, may raise after the kick",
        "hip rotates and drives the kick",
        "legs walk up, one leg swings forward and the foot strikes the ball", "kick", "kicking a ball",
        "kicks the ball", "kick the ball", "boot a ball",
    ),
    "go_jogging": _d(
        "go jogging", "head looks ahead and bobs with each stride", "arms bend at the elbows and swing fast",
        "hip moves forward steadily", "legs walk, then run with quick strides, feet push off the ground",
        "going for a jog", "goes jogging", "go jog", "jog", "run for exercise",
    ),
    "open_door": _d(
        "open a door", "head looks at the door handle", "hand grasps the handle, arm pulls the door back",
        "hip leans back while pulling", "legs walk up, may step sideways, then walk through",
        "open something", "opening a door", "opens the door", "open the door", "pull a door open",
    ),
    "clean_table": _d(
        "clean a table", "head looks down at the table", "hand wipes the surface, arm moves in circles",
        "hip bends forward over the table", "legs walk up and stand, knees slightly bent", "clean something",
        "cleaning the table", "cleans a table", "wipe a table", "wipe the table",
    ),
    "throw_ball": _d(
        "throw a ball", "head looks at the target",
        "hand picks up the ball, arm swings back and forward to release",
        "hip bends to pick up, then rotates into the throw", "legs step forward as the ball is thrown",
        "throw", "throwing a ball", "throws a ball", "toss a ball", "throw an object",
    ),
    "tidy_up": _d(
        "tidy up", "head looks down at the objects", "hands pick up objects, arms carry and put them down",
        "hip bends forward and straightens again", "legs walk or side step between places", "tidying up",
        "tidies up", "tidy up the room", "clean up", "put things in order",
    ),
    "drink_water": _d(
        "drink water", "head tilts back slightly", "hand grasps the cup, arm lifts it to the mouth",
        "hip stays still", "legs stand still", "drink", "drinking water", "drinks some water", "take a drink",
        "sip water",
    ),
    "carry_box": _d(
        "carry a box", "head looks down, then ahead",
        "hands grasp the box, arms hold it in front of the chest", "hip lowers in a crouch and rises",
        "legs crouch, stand, walk and crouch again", "carry something", "carrying a box", "carries a box",
        "move a box", "transport a box",
    ),
    "hide": _d(
        "hide", "head ducks low and looks around", "arms stay close to the body, hand may point",
        "hip lowers into a crouch, then rises", "legs crouch down, then step back or sideways", "hiding",
        "hides", "hide behind a wall", "take cover", "duck out of sight",
    ),
    "eat_meal": _d(
        "eat a meal", "head tilts slightly forward", "hand brings food to the mouth, arm bends at the elbow",
        "hip lowers onto a seat and later rises", "legs bend to sit, rest, then straighten to stand up",
        "eat", "eating a meal", "eats a meal", "have a meal", "eat food",
    ),
    "work_at_desk": _d(
        "work at a desk", "head looks down at the desk", "hands type on a keyboard, arms rest forward",
        "hip sits on a chair", "legs bend to sit, stay still, then straighten to stand up", "work",
        "working at a desk", "works at the desk", "type at a desk", "do office work",
    ),
    "relax_on_sofa": _d(
        "relax on a sofa", "head leans back and rests", "arms rest, may stretch up or fold across the chest",
        "hip sinks into the seat", "legs bend to sit and then rest still", "relax", "relaxing on the sofa",
        "relaxes on a couch", "relax on a couch", "rest on a sofa",
    ),
    "search_for_something": _d(
        "search for something", "head turns left and right, looking around",
        "arms reach down while searching", "hip bends forward to look low", "legs walk slowly, stop and bend",
        "search", "searching for something", "searches for something", "look for something",
        "hunt for something",
    ),
    "wait_for_bus": _d(
        "wait for a bus", "head looks around and may shake",
        "hand raises the wrist to check the watch, arms may fold", "hip stays still", "legs stand in place",
        "wait", "waiting for the bus", "waits for a bus", "wait at a bus stop", "stand and wait",
    ),
    "call_for_help": _d(
        "call for help", "head looks around and up", "both arms wave wildly above the head",
        "hip stays upright, may push up for a jump", "legs stand, may jump off the ground",
        "calling for help", "calls for help", "signal for help", "wave for help", "ask for help",
    ),
    "phone_call": _d(
        "make a phone call", "head tilts to one side towards the phone",
        "hand holds the phone to the ear, arm bent", "hip stays still", "legs stand, may walk a few steps",
        "communicate (vocalise)", "making a phone call", "makes a phone call", "talk on the phone",
        "phone call",
    ),
    "warm_up": _d(
        "warm up", "head stays level", "arms stretch up and circle, hands may rest on the hips",
        "hip twists and bends to the side", "legs stand wide and stay in place", "warming up", "warms up",
        "do a warm up", "stretch before exercise", "loosen up",
    ),
    "do_squats": _d(
        "do squats", "head looks ahead", "arms stretch up, then reach forward for balance",
        "hip lowers and rises repeatedly", "legs bend deeply at the knees and straighten, feet flat", "squat",
        "doing squats", "does squats", "squats", "knee bends",
    ),
    "do_jumping_jacks": _d(
        "do jumping jacks", "head stays level", "arms swing up over the head and down to the sides",
        "hip moves up and down with each jump", "legs jump apart and together, feet land softly",
        "jumping jacks", "doing jumping jacks", "does jumping jacks", "star jumps", "do jump jacks",
    ),
    "ask_question": _d(
        "ask a question", "head nods", "right arm raises high, hand may scratch the head", "hip stays still",
        "legs stand still", "raise hand", "asking a question", "asks a question", "raise a hand to ask",
        "put a hand up",
    ),
    "hail_taxi": _d(
        "hail a taxi", "head looks down the road", "the hand waves, arm swings side to side",
        "hip stays upright", "legs stand, then walk forward", "hail", "hailing a taxi", "hails a taxi",
        "flag down a taxi", "call a cab",
    ),
    "give_directions": _d(
        "give directions", "head turns to look where the hand points",
        "right arm raises and points, then points again", "hip turns with the body", "legs turn in place",
        "point", "giving directions", "gives directions", "show the way", "point the way",
    ),
    "take_nap": _d(
        "take a nap", "head rests on the ground", "arms lie still beside the body",
        "hip lowers to the floor and lies flat", "legs bend to lie down, lie still, then push to get up",
        "lie", "sleep", "taking a nap", "takes a nap", "nap", "lie down and sleep",
    ),
    "do_situps": _d(
        "do sit ups", "head curls up towards the knees", "hands rest behind the head, arms bend",
        "hip stays on the floor as the torso curls up", "legs bend at the knees, feet flat on the floor",
        "sit up", "doing sit-ups", "does sit ups", "sit-ups", "crunches",
    ),
    "shadow_boxing": _d(
        "shadow boxing", "head stays low behind the fists",
        "fists punch forward, arms extend and retract fast", "hip rotates with each punch",
        "legs bounce, one leg may kick, feet side step", "punch", "fight", "doing shadow boxing",
        "shadow-boxing", "shadowboxing", "box",
    ),
    "push_cart": _d(
        "push a cart", "head looks ahead", "hands grip the handle, arms push forward", "hip leans forward",
        "legs walk forward, pushing off with the feet", "push", "pushing a cart", "pushes a cart",
        "push a trolley", "push a shopping cart",
    ),
    "salute_flag": _d(
        "salute the flag", "head raises and looks straight ahead, may bow",
        "right hand raises to the forehead, elbow out", "hip stays upright",
        "legs stand straight and together", "salute", "saluting the flag", "salutes a flag", "give a salute",
    ),
    "play_hopscotch": _d(
        "play hopscotch", "head looks down at the ground", "arms swing out for balance",
        "hip bounces up and down", "legs hop on one foot and jump forward on both", "hop", "play",
        "playing hopscotch", "plays hopscotch", "hop and jump",
    ),
    "walk": _d(
        "walk", "head looks forward", "arms swing at the sides", "hip sways with each step",
        "legs step forward in turn, feet push off the ground", "walking", "walks", "walk straight",
        "walking along", "walk along", "walk on", "walk forward", "stroll",
    ),
    "run": _d(
        "run", "head looks forward and bobs", "arms bend and pump fast", "hip drives forward",
        "legs take long quick strides, feet leave the ground", "running", "runs", "run fast", "sprint",
        "run forward",
    ),
    "wave": _d(
        "wave", "head faces the person waved at", "hand raises and waves from side to side, arm bent",
        "hip stays still", "legs stand still", "waving", "waves", "wave hand", "waving hello", "wave hello",
    ),
    "stand": _d(
        "stand", "head stays level", "arms hang at the sides", "hip stays still",
        "legs stand straight, feet flat", "standing", "stands", "stand still", "standing still", "stay put",
    ),
}
# fmt: on

# --- BABEL action categories (act_cat), reproduced as far as we could (see the module docstring) -------
# fmt: off
BABEL: dict[str, PartDescription] = {
    d.name: d
    for d in (
        _d("walk", "head looks forward", "arms swing at the sides", "hip sways with each step",
           "legs step forward in turn", "walking", "stroll"),
        _d("stand", "head stays level", "arms hang at the sides", "hip stays still",
           "legs stand straight, feet flat", "standing", "stand still"),
        _d("hand movements", "head looks at the hands", "hands move and fingers gesture, arms bent",
           "hip stays still", "legs stand still", "move hands", "hand motion"),
        _d("turn", "head turns first to the new direction", "arms swing slightly with the turn",
           "hip rotates around", "feet pivot and step around", "turn around", "rotate"),
        _d("interact with/use object", "head looks at the object", "hands hold and handle the object",
           "hip stays or leans slightly", "legs stand still", "use an object", "handle something"),
        _d("arm movements", "head stays level", "arms raise, lower and swing", "hip stays still",
           "legs stand still", "move arms", "arm motion"),
        _d("t pose", "head looks straight ahead", "arms stretch straight out to the sides",
           "hip stays still and upright", "legs stand straight together", "t-pose", "arms out to the sides"),
        _d("step", "head looks down at the feet", "arms swing a little", "hip shifts over the stepping leg",
           "one leg lifts and the foot steps down", "take a step", "step forward"),
        _d("backwards movement", "head glances back", "arms swing at the sides", "hip moves backwards",
           "legs step backwards, feet land toe first", "walk backwards", "move back"),
        _d("raising body part", "head may look up", "arm or hand lifts upwards", "hip stays still",
           "a leg may lift off the ground", "raise", "lift a limb"),
        _d("look", "head turns and the eyes look around", "arms stay at the sides", "hip stays still",
           "legs stand still", "look around", "glance"),
        _d("touch object", "head looks at the object", "hand reaches out and touches the object",
           "hip leans towards it", "legs stand still", "touch something", "feel an object"),
        _d("leg movements", "head stays level", "arms stay at the sides for balance", "hip shifts weight",
           "legs lift, swing and bend", "move legs", "leg motion"),
        _d("forward movement", "head looks ahead", "arms swing forward and back", "hip moves forward",
           "legs step forward", "move forward", "go forward"),
        _d("circular movement", "head follows the circle", "arms trace circles", "hip rotates in a circle",
           "legs move around in a circle", "move in a circle", "circle"),
        _d("stretch", "head tilts back", "arms reach up high and out", "hip bends to the side",
           "legs stand wide, may lunge", "stretching", "stretch out"),
        _d("jump", "head rises and lands", "arms swing up to lift the body", "hip pushes up",
           "legs bend then push off, feet leave the ground and land", "jumping", "leap"),
        _d("touching body part", "head may tilt towards the hand", "hand touches another part of the body",
           "hip stays still", "legs stand still", "touch body", "touch oneself"),
        _d("sit", "head stays level", "arms rest on the thighs", "hip lowers onto a seat",
           "legs bend at the knees, feet flat", "sitting", "sit down"),
        _d("place something", "head looks down at the spot", "hand lowers the object and lets go",
           "hip bends forward", "knees bend slightly", "put down", "set something down"),
        _d("take/pick something up", "head looks down at the object",
           "hand reaches down and grasps it, arm lifts", "hip bends forward", "knees bend, then straighten",
           "pick up", "take something"),
        _d("run", "head looks forward", "arms bend and pump fast", "hip drives forward",
           "legs take quick strides, feet leave the ground", "running", "sprint"),
        _d("bend", "head lowers towards the ground", "arms hang down or reach low",
           "hip bends forward deeply", "legs stay straight or bend slightly", "bend over", "lean down"),
        _d("throw", "head looks at the target", "arm swings back then forward and the hand releases",
           "hip rotates into the throw", "front leg steps forward", "toss", "throwing"),
        _d("foot movements", "head looks down at the feet", "arms stay at the sides", "hip shifts weight",
           "feet tap, twist or slide", "move feet", "foot motion"),
        _d("a pose", "head looks straight ahead", "arms hang slightly out from the body", "hip stays still",
           "legs stand slightly apart", "a-pose", "rest pose"),
        _d("stand up", "head rises forward and up", "hands push on the thighs or seat", "hip lifts up",
           "legs straighten at the knees", "get up", "rise"),
        _d("lowering body part", "head may look down", "arm or hand moves downwards", "hip may lower",
           "a leg may lower to the ground", "lower", "put down a limb"),
        _d("sideways movement", "head looks ahead or to the side", "arms stay out for balance",
           "hip shifts sideways", "legs step to the side", "side step", "move sideways"),
        _d("move up/down incline", "head looks at the slope", "arms swing for balance",
           "hip leans into the slope", "legs climb or step down, knees bend", "walk up stairs", "climb"),
        _d("action with ball", "head follows the ball", "hands throw, catch or bounce the ball",
           "hip turns with the play", "legs move and may kick the ball", "play with a ball", "ball game"),
        _d("kick", "head looks at the target", "arms swing out for balance", "hip rotates and drives the leg",
           "one leg swings forward and the foot strikes", "kicking", "kick forward"),
        _d("gesture", "head nods or turns to the listener", "hands and arms make a sign", "hip stays still",
           "legs stand still", "make a gesture", "signal"),
        _d("head movements", "head nods, shakes or tilts", "arms stay at the sides", "hip stays still",
           "legs stand still", "move head", "nod"),
        _d("jog", "head looks forward and bobs", "arms bend and swing", "hip moves forward steadily",
           "legs take short running strides", "jogging", "run slowly"),
        _d("grasp object", "head looks at the object", "hand closes around the object, arm reaches",
           "hip stays still", "legs stand still", "grab", "hold something"),
        _d("waist movements", "head stays level", "hands may rest on the hips", "hip twists and circles",
           "legs stand apart", "move the waist", "twist the waist"),
        _d("lift something", "head looks at the object", "hands grip it, arms pull it upwards",
           "hip bends then straightens", "knees bend then extend", "lift", "raise an object"),
        _d("knee movement", "head looks down", "hands may rest on the knees", "hip shifts",
           "knees bend and straighten", "bend knees", "knee bend"),
        _d("wave", "head faces the person waved at", "hand raises and waves side to side", "hip stays still",
           "legs stand still", "waving", "wave hand"),
        _d("move something", "head looks at the object", "hands push or pull the object, arms extend",
           "hip leans into the effort", "legs step with the object", "move an object", "shift something"),
        _d("swing body part", "head stays level", "arms swing back and forth", "hip sways",
           "a leg may swing forward and back", "swing", "swing arms"),
        _d("catch", "head follows the incoming object", "hands reach out and close on it",
           "hip shifts towards the object", "legs step to reach it", "catching", "catch a ball"),
        _d("dance", "head moves with the rhythm", "arms swing and wave to the music", "hip sways and turns",
           "legs step, turn and bounce", "dancing", "dance moves"),
        _d("lean", "head tilts in the lean direction", "arms hang or reach out", "hip tilts and shifts",
           "legs stay planted", "lean over", "tilt the body"),
        _d("greet", "head nods or bows", "hand raises to wave or shake hands", "hip may bend for a bow",
           "legs stand still", "greeting", "say hello"),
        _d("poses", "head holds still", "arms hold a fixed position", "hip holds still", "legs hold a stance",
           "pose", "strike a pose"),
        _d("touching face", "head tilts towards the hand", "hand raises and touches the face",
           "hip stays still", "legs stand still", "touch face", "rub face"),
        _d("sports move", "head follows the play", "arms swing with force", "hip rotates powerfully",
           "legs lunge and push off", "sport move", "athletic move"),
        _d("exercise/training", "head stays level", "arms lift, push and stretch", "hip bends and rises",
           "legs squat, lunge or jump", "exercise", "workout"),
        _d("clean something", "head looks at the surface", "hand wipes back and forth", "hip bends forward",
           "legs stand, knees slightly bent", "clean", "wipe"),
        _d("punch", "head stays behind the fists", "fist shoots forward, arm extends",
           "hip rotates with the punch", "legs stay in a boxing stance", "punching", "hit"),
        _d("squat", "head looks ahead", "arms reach forward for balance", "hip lowers towards the ground",
           "legs bend deeply at the knees", "squatting", "crouch"),
        _d("scratch", "head tilts towards the hand", "fingers scratch the skin, hand rubs", "hip stays still",
           "legs stand still", "scratching", "scratch head"),
        _d("hop", "head bobs up and down", "arms swing for balance", "hip lifts with each hop",
           "one leg pushes off and lands on the same foot", "hopping", "hop on one foot"),
        _d("play sport", "head follows the ball or opponent", "arms swing and reach", "hip turns quickly",
           "legs run, jump and change direction", "sports", "play a game"),
        _d("stumble", "head jerks forward", "arms fling out to catch balance", "hip lurches",
           "legs trip and step quickly", "trip", "stagger"),
        _d("crossing limbs", "head stays level", "arms fold across the chest", "hip stays still",
           "legs may cross at the ankles", "cross arms", "fold arms"),
        _d("perform", "head faces the audience", "arms gesture expressively", "hip turns and sways",
           "legs step and pose", "performance", "act"),
        _d("martial art", "head stays focused ahead", "fists and open hands strike and block",
           "hip rotates sharply", "legs kick and hold a stance", "karate", "kung fu"),
    )
}
# fmt: on


def _index() -> dict[str, PartDescription]:
    """Normalised name or synonym -> entry; synthetic entries win over BABEL categories of the same text."""
    index: dict[str, PartDescription] = {}
    for desc in [*SYNTHETIC.values(), *BABEL.values()]:
        for text in (desc.name, *desc.synonyms):
            index.setdefault(match_key(text), desc)
    return index


_INDEX = _index()


def lookup(label: str) -> PartDescription | None:
    """The hand-written entry whose name or synonym matches ``label`` (normalised), or None."""
    return _INDEX.get(match_key(label))


def describe(label: str, fallback: bool = True) -> PartDescription:
    """The description of the class ``label``: its hand-written entry, renamed to ``label`` (so that the
    prompts use the class's own text) and with the entry's name among its synonyms; else the template."""
    entry = lookup(label)
    if entry is None:
        if not fallback:
            raise KeyError(
                f"no hand-written GAP description for the class {label!r} (key {match_key(label)!r})"
            )
        return template_description(label)
    synonyms = tuple(s for s in dict.fromkeys((entry.name, *entry.synonyms)) if s != label)
    return PartDescription(label, entry.head, entry.hands, entry.hip, entry.legs, synonyms)


def class_descriptions(labels: list[str], fallback: bool = True) -> list[list[str]]:
    """``[name, head, hands, hip, legs, *synonyms]`` for every class text (the ``gap_ctrgcn`` argument)."""
    return [describe(label, fallback).as_list() for label in labels]


def coverage(labels: list[str]) -> list[str]:
    """The class texts that have no hand-written entry (they get the template)."""
    return [label for label in labels if lookup(label) is None]
