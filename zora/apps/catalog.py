"""The models that ship, and how a MODEL argument becomes a Model.

A MODEL is a shipped model's name (``zora list``), ``path/to/file.py:function`` (a
function of the user's that returns a Model), or a saved model file (``state.xml``),
which continues where it was saved. ``--set name=value`` overrides either a
keyword parameter of the model's function (``rows=30``) or, after the model is built, a
property of a component in it (``edges.stiffness=50``).
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from zora.core.errors import UserCodeError, ZoraError, raised_at
from zora.model import Model


class ModelSpecError(ZoraError, ValueError):
    """A MODEL argument or a --set override that cannot be used."""


@dataclass(frozen=True)
class ShippedModel:
    """One entry of the catalogue: a name, the factory's import path and a description."""

    name: str
    target: str  # "package.module:function"
    description: str

    def factory(self) -> Callable[..., Model]:
        module, _, func = self.target.partition(":")
        return getattr(importlib.import_module(module), func)


CATALOG: dict[str, ShippedModel] = {
    m.name: m
    for m in (
        ShippedModel("hanging-net", "zora.apps.examples.hanging_net:hanging_net",
                     "a grid of particles and springs hung from its corners settles into a "
                     "catenary-like net"),
        ShippedModel("quadmesher", "zora.apps.quadmesher.build:quadmesher",
                     "the QuadMesher pavilion: a quad mesh grows on a 2 m sphere from a "
                     "rhombic dodecahedron (--scene pavilion.json)"),
        ShippedModel("twister", "zora.apps.twister.build:twister",
                     "the Groningen Twister: about 150 columns find their places, sizes and "
                     "tilts under a slab (--habitat plan.json|plan.dxf)"),
    )
}


# the packages that register component types and exporters
APPLICATIONS = ("zora.apps.twister", "zora.apps.quadmesher")


def import_applications() -> None:
    """Import the shipped applications so their types and exporters are registered."""
    for name in APPLICATIONS:
        importlib.import_module(name)


def load_factory(spec: str) -> tuple[str, Callable[..., Model]]:
    """The display name and factory function for a MODEL argument."""
    if spec in CATALOG:
        return spec, CATALOG[spec].factory()
    path_part, sep, func = spec.rpartition(":")
    if sep and path_part.endswith(".py"):
        path = Path(path_part)
        if not path.is_file():
            raise ModelSpecError(f"{path}: no such file")
        module_spec = importlib.util.spec_from_file_location(f"zora_user_{path.stem}", path)
        module = importlib.util.module_from_spec(module_spec)
        try:
            module_spec.loader.exec_module(module)
        except Exception as exc:  # the user's file failed to import: say where and why
            raise UserCodeError(f"{raised_at(exc, path)}: cannot be loaded: "
                                f"{type(exc).__name__}: {exc}") from exc
        factory = getattr(module, func, None)
        if not callable(factory):
            raise ModelSpecError(f"{path}: has no function {func!r}")
        return f"{path.name}:{func}", factory
    if spec.endswith(".py"):
        raise ModelSpecError(f"{spec}: say which function builds the model, as "
                             f"{spec}:function{_functions_hint(Path(spec))}")
    known = ", ".join(CATALOG)
    raise ModelSpecError(f"unknown model {spec!r}; shipped models: {known}; "
                         f"or give path/to/file.py:function")


def _functions_hint(path: Path) -> str:
    """`` (functions in it: a, b)`` from the file's top-level definitions, unexecuted."""
    import ast

    try:
        tree = ast.parse(path.read_text(encoding="utf-8"))
    except (OSError, SyntaxError, ValueError):
        return "" if path.is_file() else f" (and {path}: no such file)"
    names = [n.name for n in tree.body if isinstance(n, ast.FunctionDef)
             and not n.name.startswith("_")]
    return f" (functions in it: {', '.join(names)})" if names else ""


def parse_overrides(items: list[str], option: str = "--set") -> dict[str, str]:
    """``["a=1", "b.c=x"]`` -> ``{"a": "1", "b.c": "x"}`` (``option`` names the flag
    they came with, for the error)."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise ModelSpecError(f"{option} {item!r}: expected name=value")
        out[name.strip()] = value.strip()
    return out


def _convert(text: str, like: Any, what: str) -> Any:
    try:
        if isinstance(like, bool):
            lowered = text.lower()
            if lowered not in ("true", "false", "1", "0", "yes", "no"):
                raise ValueError
            return lowered in ("true", "1", "yes")
        if isinstance(like, int):
            return int(text)
        if isinstance(like, float):
            return float(text)
    except ValueError:
        kind = "true or false" if isinstance(like, bool) else \
            "a whole number" if isinstance(like, int) else "a number"
        raise ModelSpecError(f"--set {what}={text}: expected {kind}") from None
    return text


def _like(param: inspect.Parameter) -> Any:
    """A value of the type a factory's parameter takes: its default, or for a default of
    None (``edge_length: float | None = None``), the annotation's number type."""
    if param.default is not inspect.Parameter.empty and param.default is not None:
        return param.default
    annotation = str(param.annotation)
    for name, like in (("bool", False), ("float", 0.0), ("int", 0)):
        if name in annotation:
            return like
    return ""


def _convert_property(component: Any, prop_name: str, text: str, what: str) -> Any:
    prop = component.property_meta(prop_name)
    kinds = {"float": 0.0, "int": 0, "bool": False, "str": "", "choice": ""}
    if prop.kind in kinds:
        return _convert(text, kinds[prop.kind], what)
    if prop.kind == "vec3":
        parts = text.split(",")
        try:
            return [float(p) for p in parts]
        except ValueError:
            raise ModelSpecError(f"--set {what}={text}: expected x,y,z") from None
    if prop.kind == "array":
        raise ModelSpecError(f"--set {what}: an array (bulk state, {prop.shape_text}) "
                             f"cannot be set from the command line; set it in Python or "
                             f"in a saved file")
    raise ModelSpecError(f"--set {what}: a {prop.kind} property cannot be set from the "
                         f"command line")


def _set_properties(model: Model, name: str, overrides: dict[str, str],
                    params: Any = ()) -> None:
    """Apply ``--set`` overrides, all of one component in one call (its rules between
    properties see them together)."""
    batches: dict[int, tuple[Any, dict[str, Any], list[str]]] = {}
    for key, text in overrides.items():
        path, _, prop_name = key.rpartition(".")
        target = model.find(path) if path else model
        if target is None or prop_name not in target.properties():
            choices = ", ".join(p for p in params if p != "seed")
            hint = f"parameters: {choices}; or component.property" if choices else \
                "give component.property"
            raise ModelSpecError(f"--set {key}: {name} has no parameter {key!r} ({hint})")
        if target.property_meta(prop_name).readonly:
            raise ModelSpecError(f"--set {key}: read-only (state the model keeps, not a "
                                 f"parameter)")
        value = _convert_property(target, prop_name, text, key)
        batch = batches.setdefault(id(target), (target, {}, []))
        batch[1][prop_name] = value
        batch[2].append(key)
    for target, values, keys in batches.values():
        try:
            target.set_properties(**values)
        except ValueError as exc:
            raise ModelSpecError(f"--set {', '.join(keys)}: {exc}") from None


def build_model(spec: str, overrides: dict[str, str] | None = None,
                seed: int | None = None) -> tuple[str, Model]:
    """Build the model named by ``spec`` with ``overrides`` applied; returns (name, model)."""
    overrides = dict(overrides or {})
    if spec.endswith(".xml") and spec not in CATALOG:
        from zora.io import load

        model = load(spec)
        if seed is not None:
            raise ModelSpecError(f"{spec}: a saved model carries its random state; "
                                 f"--seed cannot change it")
        _set_properties(model, Path(spec).name, overrides)
        return Path(spec).name, model
    name, factory = load_factory(spec)
    params = inspect.signature(factory).parameters
    kwargs: dict[str, Any] = {}
    for key in ("habitat", "scene"):
        if key in overrides and key not in params:
            raise ModelSpecError(f"--{key}: {name} does not take a {key} file")
    for key in list(overrides):
        if key in params:
            kwargs[key] = _convert(overrides.pop(key), _like(params[key]), key)
    if seed is not None and "seed" in params:
        kwargs["seed"] = seed
    try:
        model = factory(**kwargs)
    except ZoraError:
        raise
    except (ValueError, TypeError) as exc:  # the factory's refusal of a parameter
        raise ModelSpecError(f"{name}: {exc}") from None
    except Exception as exc:  # a bug in the model's code: where and what, in one line
        source = inspect.getsourcefile(factory)
        raise UserCodeError(f"{raised_at(exc, source)}: {type(exc).__name__}: {exc} "
                            f"(building {name})") from exc
    if not isinstance(model, Model):
        raise ModelSpecError(f"{name}: returned {type(model).__name__}, not a zora.Model")
    if seed is not None and "seed" not in params:
        model.seed = seed
        import numpy as np

        model.rng = np.random.Generator(np.random.PCG64(seed))
    _set_properties(model, name, overrides, params)
    return name, model


def model_parameters(spec: str) -> dict[str, Any]:
    """The keyword parameters of a model's factory and their defaults."""
    _, factory = load_factory(spec)
    return {k: p.default for k, p in inspect.signature(factory).parameters.items()
            if p.default is not inspect.Parameter.empty}
