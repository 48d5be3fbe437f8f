"""timm-style model registry: ``@register_model`` builders, ``create_model`` and ``list_models``.

A builder is a function ``name(**kwargs) -> nn.Module`` whose keyword arguments are JSON-able
(numbers, strings, lists, dicts). ``create_model`` records the name and the arguments on the module
(``model.model_name``, ``model.model_args``) so that a checkpoint can be rebuilt from its config.

Pretrained weights are named ``<model>.<tag>`` (``ctrgcn.synth_cpu``) as in timm; their configs (source,
recipe, data, numbers) live in ``sasi_zoo.hub.pretrained_cfgs``. ``create_model(name, pretrained=True |
"tag")`` and ``create_model("name.tag")`` load them through ``sasi_zoo.from_pretrained`` (imported lazily:
loading is the hub layer's job, the registry only names what exists).
"""

from __future__ import annotations

import fnmatch
from collections.abc import Callable
from typing import Any

from torch import nn

Builder = Callable[..., nn.Module]

_MODEL_BUILDERS: dict[str, Builder] = {}
_MODEL_MODULES: dict[str, str] = {}
_TINY_CONFIGS: dict[str, dict[str, Any]] = {}


def register_model(fn: Builder | None = None, *, tiny: dict[str, Any] | None = None) -> Any:
    """Register a builder under its function name; a second builder with the same name is an error.

    Use bare (``@register_model``) or with ``tiny=`` (``@register_model(tiny={"base_channels": 8})``): the
    keyword overrides that make a CPU-test-sized version of the model, used by the test parametrised over
    every registered model.
    """

    def decorate(builder: Builder) -> Builder:
        name = builder.__name__
        if name in _MODEL_BUILDERS and _MODEL_BUILDERS[name] is not builder:
            raise ValueError(
                f"model {name!r} is registered twice ({_MODEL_MODULES[name]} and {builder.__module__})"
            )
        _MODEL_BUILDERS[name] = builder
        _MODEL_MODULES[name] = builder.__module__
        _TINY_CONFIGS[name] = dict(tiny or {})
        return builder

    return decorate(fn) if fn is not None else decorate


def tiny_config(name: str) -> dict[str, Any]:
    """The keyword overrides registered for a test-sized ``name`` (empty when none were given)."""
    _import_all()
    return dict(_TINY_CONFIGS[name])


def list_models(pattern: str = "*", module: str | None = None, pretrained: bool = False) -> list[str]:
    """Sorted names of the registered models that match a shell-style ``pattern``.

    ``module`` keeps only the models defined under that part of the package, as timm does
    (``list_models(module="backbones")``, ``"segmenters"``). ``pretrained=True`` lists the ``name.tag``
    ids of the registered pretrained configs instead (``ctrgcn.synth_cpu``), filtered the same way.
    """
    _import_all()
    if pretrained:
        from sasi_zoo.hub.pretrained_cfgs import list_pretrained

        ids = [
            i
            for i in list_pretrained()
            if fnmatch.fnmatch(i, pattern) or fnmatch.fnmatch(i.split(".")[0], pattern)
        ]
        if module is not None:
            ids = [i for i in ids if i.split(".")[0] in list_models(module=module)]
        return sorted(ids)
    names = (n for n in _MODEL_BUILDERS if fnmatch.fnmatch(n, pattern))
    if module is not None:
        names = (n for n in names if f".{module}." in f"{_MODEL_MODULES[n]}.")
    return sorted(names)


def model_module(name: str) -> str:
    """The module that defines the registered model ``name`` (its docstring cites the paper)."""
    _import_all()
    return _MODEL_MODULES[name]


def is_model(name: str) -> bool:
    _import_all()
    return name in _MODEL_BUILDERS


def create_model(name: str, pretrained: bool | str = False, **kwargs: Any) -> nn.Module:
    """Build a registered model; ``kwargs`` override the builder's defaults.

    ``pretrained=True`` loads the model's default pretrained tag, ``pretrained="tag"`` (or ``name.tag``)
    that tag, in eval mode; ``kwargs`` then override the stored arguments (``num_classes`` re-initialises
    the classifier only).
    """
    _import_all()
    base, _, tag = name.partition(".")
    if tag or pretrained:
        if pretrained and not isinstance(pretrained, (bool, str)):
            raise TypeError(f"pretrained must be a bool or a tag name, got {type(pretrained).__name__}")
        if tag and isinstance(pretrained, str) and pretrained != tag:
            raise ValueError(f"{name!r} names tag {tag!r} but pretrained={pretrained!r}")
        from sasi_zoo.hub.pretrained_cfgs import load_pretrained

        return load_pretrained(base, tag or (pretrained if isinstance(pretrained, str) else None), **kwargs)
    if name not in _MODEL_BUILDERS:
        close = [n for n in _MODEL_BUILDERS if name.split("_")[0] in n]
        hint = f" Did you mean one of {close}?" if close else ""
        raise KeyError(f"unknown model {name!r}.{hint} Registered: {sorted(_MODEL_BUILDERS)}")
    model = _MODEL_BUILDERS[name](**kwargs)
    model.model_name = name
    model.model_args = dict(kwargs)
    return model


def _import_all() -> None:
    """Import the model families so that their ``@register_model`` decorators run."""
    import sasi_zoo.models  # noqa: F401
