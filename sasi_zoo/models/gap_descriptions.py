"""Per-class body-part descriptions and synonyms for GAP's text prompts, for the zoo's label sets.

The descriptions are data: ``gap_descriptions.json`` next to this file (package data), read once by
``load_descriptions``; this module holds only their structure, the prompt builders and the matching.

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
``proc_label`` (lower case, punctuation dropped, verbs lemmatised word by word with the JSON file's
``lemmas``, a copy of the synthetic benchmark's ``process_label`` table so that models need not import
``sasi_zoo.data``; ``tests/test_gap.py`` keeps the two equal), hyphens become spaces and articles (a, an,
the) are dropped; it is looked up among the normalised names and synonyms of the entries.
The prompts use the class's own text as ``name``.

**Template fallback** for a class without a hand-written entry (documented in ``docs/gap.md``): the
global synonyms are the class text alone, and each part reads
``"the head moves as a person does {name}"``, ``"the hands and arms move as ..."``,
``"the hip moves as ..."``, ``"the legs and feet move as ..."``; ``describe(..., fallback=False)``
raises instead, ``coverage`` lists which classes use the template.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from functools import cache
from importlib import resources

NUM_PART_TYPES = 4  # head, hands, hip, legs (the global type j = 0 is the synonym pool)
PART_NAMES = ("head", "hands", "hip", "legs")
_ARTICLES = {"a", "an", "the"}
DATA_FILE = "gap_descriptions.json"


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
    lemmas = load_descriptions()["lemmas"]
    text = text.replace("-", " ").replace("/", " ")
    words = re.sub(r"[^a-z0-9\- ]+", " ", text.lower()).split()  # proc_label: lower case, no punctuation
    words = [lemmas.get(w, w) for w in words]
    return " ".join(w for w in words if w not in _ARTICLES)


@cache
def load_descriptions() -> dict:
    """The package data file: ``{"lemmas": {form: lemma}, "synthetic": {action: fields}, "babel": {act_cat:
    fields}}``, fields being ``[name, head, hands, hip, legs, *synonyms]``."""
    path = resources.files(__package__).joinpath(DATA_FILE)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise RuntimeError(
            f"{path}: cannot read GAP's class descriptions ({err}); reinstall sasi_zoo"
        ) from err


def _entries(section: str) -> dict[str, PartDescription]:
    return {k: PartDescription.from_list(v) for k, v in load_descriptions()[section].items()}


SYNTHETIC = _entries("synthetic")  # the synthetic benchmark's holistic actions (data/synthetic/grammar.py)
BABEL = _entries("babel")  # BABEL action categories (act_cat), as far as we could reproduce them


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
