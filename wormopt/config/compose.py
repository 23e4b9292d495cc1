"""Compose ``conf/`` with overrides and turn every failure into one line (:class:`ConfigError`)."""

from __future__ import annotations

import copy
import os
import re
import secrets
from collections import OrderedDict
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Sequence, TypeVar

from wormopt.errors import ConfigError

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"
PRIMARY = "wormopt"
T = TypeVar("T")


def _register_resolvers() -> None:
    from omegaconf import OmegaConf

    if not OmegaConf.has_resolver("wormopt_uid"):
        # cached per config object, so a run's directory name is resolved once
        OmegaConf.register_new_resolver("wormopt_uid", lambda: secrets.token_hex(3), use_cache=True)


def setup() -> None:
    """Register the schema and resolvers (idempotent); call before Hydra composes."""
    from wormopt.config import schema

    schema.register()
    _register_resolvers()


def _unknown_choice(exc: BaseException) -> str | None:
    """The one line of a value a choice (an Enum field of the schema) does not hold, or None for another error."""
    from wormopt.model.choice import Choice, unknown

    for err in (exc, exc.__cause__):
        node = getattr(err, "child_node", None)
        choice = getattr(node, "enum_type", None)
        if isinstance(choice, type) and issubclass(choice, Choice) and getattr(err, "full_key", None):
            return unknown(str(err.full_key), err.value, choice)  # type: ignore[union-attr]
    return None


def one_line(exc: BaseException) -> str:
    """The first meaningful line of a Hydra/OmegaConf error, with its options or key appended."""
    choice = _unknown_choice(exc)
    if choice is not None:
        return choice
    text = str(exc).strip()
    missing = re.search(r"Could not find '([^/']+)/([^']+)'", text)
    if missing:
        options = re.findall(r"^\s+(\S+)$", text, flags=re.M)
        return f"unknown {missing.group(1)} '{missing.group(2)}': choose one of {', '.join(options)}"
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    head = lines[0] if lines else type(exc).__name__
    extra = next((ln for ln in lines[1:] if ln.startswith(("full_key", "Key '"))), "")
    cause = exc.__cause__
    if cause is not None and not extra:
        sub = [ln.strip() for ln in str(cause).splitlines() if ln.strip()]
        extra = sub[0] if sub and sub[0] not in head else ""
    return f"{head} ({extra})" if extra else head


@contextmanager
def session() -> Iterator[None]:
    """Hydra initialised on ``conf/`` for the block: :func:`compose` inside it reuses that, and a run
    composed in it can be handed to Hydra's ``run_job`` (``runs/launcher.py``) without composing again."""
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    setup()
    if GlobalHydra.instance().is_initialized():
        yield
        return
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        yield


# composed configs by everything a composition reads, never handed out themselves (copies are): Hydra composes in
# about 0.2 s, a deep copy takes a twentieth of that, and a process composes one setting again and again (a sweep's
# plan and its report, a test's run and its checks)
_COMPOSED: OrderedDict[tuple, Any] = OrderedDict()
_COMPOSED_MAX = 64


def _user_presets() -> tuple:
    """The state of ``./conf`` (Hydra's searchpath ``file://conf``, the user's own presets): each YAML file's path,
    size and modification time, so an edited or new preset composes afresh."""
    root = Path("conf")
    if not root.is_dir():
        return ()
    files = ((p, p.stat()) for p in root.rglob("*.yaml"))
    return tuple(sorted((str(p), st.st_size, st.st_mtime_ns) for p, st in files))


def compose(overrides: Sequence[str] = (), *, with_hydra: bool = False) -> Any:
    """The composed config for ``overrides``, a config of the caller's own; raises :class:`ConfigError` with one line
    on failure. Compositions are kept (:data:`_COMPOSED`) by the overrides, the working directory and ``./conf``'s
    files; interpolations (a run directory's time and random suffix) stay unresolved in what is kept."""
    from hydra import compose as hydra_compose
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    key = (tuple(overrides), with_hydra, os.getcwd(), _user_presets())
    if key not in _COMPOSED:
        try:
            with session():
                cfg = hydra_compose(config_name=PRIMARY, overrides=list(overrides), return_hydra_config=with_hydra)
        except (HydraException, OmegaConfBaseException, ValueError) as exc:
            raise ConfigError(one_line(exc)) from exc
        _COMPOSED[key] = cfg
        if len(_COMPOSED) > _COMPOSED_MAX:
            _COMPOSED.popitem(last=False)
    _COMPOSED.move_to_end(key)
    return copy.deepcopy(_COMPOSED[key])


def typed(node: Any, cls: type[T], key: str) -> T:
    """The section ``key`` as its dataclass through ``OmegaConf.to_object``: ``node`` is the composed section (a
    DictConfig of ``cls``), an untyped DictConfig or a dict (merged onto ``cls``'s defaults), None (the defaults) or
    already a ``cls``. A key ``cls`` lacks or a value of the wrong type is one line (:class:`ConfigError`)."""
    if isinstance(node, cls):
        return node
    from omegaconf import DictConfig, OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    try:
        if not (isinstance(node, DictConfig) and OmegaConf.get_type(node) is cls):
            data = OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else dict(node or {})
            merged = OmegaConf.merge({key: OmegaConf.structured(cls)}, {key: data})  # errors name key.field
            assert isinstance(merged, DictConfig)
            node = merged[key]
        out = OmegaConf.to_object(node)
    except OmegaConfBaseException as exc:
        raise ConfigError(one_line(exc)) from exc
    assert isinstance(out, cls)
    return out
