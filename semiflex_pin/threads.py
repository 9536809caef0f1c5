"""Thread safety and pickling shared by every layer: the locks of objects with scratch state.

The rule of the package (see the *Threads and processes* page of the documentation):

* every public call is safe to run from several threads at once, on one arm or on
  several, and gives the bits that the same calls made one after the other give;
* an object that keeps scratch state between calls (a Pinocchio ``Data``, a ``q``
  buffer, a model whose payload body is set per call) holds a lock, :func:`new_lock`,
  and every use of that state is made holding it: threads share the object and its one
  ``Data`` (a ``pin.Data`` costs about 33 B·nv³, so none is made per call), and the
  calls on it run one at a time (Pinocchio's Python calls hold the interpreter lock
  anyway: threads give no speed-up on one arm's Pinocchio calls). The one exception is
  the arm's single forward kinematics, the cheapest call, where a lock would cost about
  10 %: the thread that built the arm uses ``arm.data`` and its ``q`` buffer, any other
  thread a pair of its own made at its first call (``ArmModel._thread_buffers``); the
  arm's other calls on its model (Jacobians, IK, the deflection models' set-up) share that
  thread's Data (``ArmModel.thread_data``: one Data per model and thread, none for a
  large model);
* every arm and deflection model pickles (and deep-copies): a lock, a ``Data``, compiled
  code and other caches are left out of the pickled state (:func:`state_without`) and
  made anew when it is loaded (:func:`restore_state`), so that a copy gives the bits of
  the original.

The attributes of the objects on the hot paths (the arm, its layout) stay inline: CPython
3.11 keeps an object's attributes in a compact array, read by a specialised instruction,
until something asks for its ``__dict__``; from then on the object has a real dict for
good, and every attribute read of it takes a slower lookup (the single FK: about +6 %
instructions). ``functools.cached_property`` asks for it; :class:`cached_attribute` and
:func:`restore_state` do not.

It imports nothing of the package.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from functools import cached_property, wraps
from typing import Any, Concatenate, ParamSpec, Protocol, TypeVar

__all__ = ["Guarded", "cached_attribute", "locked", "new_lock", "restore_state", "state_without"]

_P = ParamSpec("_P")
_R = TypeVar("_R")


class Guarded(Protocol):
    """An object whose scratch state its :attr:`lock` guards."""

    @property
    def lock(self) -> threading.RLock:
        """The lock held while the object's scratch state is in use."""
        ...


_G = TypeVar("_G", bound=Guarded)
_T = TypeVar("_T")


def new_lock() -> threading.RLock:
    """A new re-entrant lock for an object's scratch state (a call may nest another)."""
    return threading.RLock()


def locked(function: Callable[Concatenate[_G, _P], _R]) -> Callable[Concatenate[_G, _P], _R]:
    """Run ``function(obj, ...)`` holding ``obj.lock`` (a method, or a function of one object).

    Args:
        function: A function whose first argument has a ``lock`` (:class:`Guarded`).

    Returns:
        The same function, run with the lock held.
    """

    @wraps(function)
    def run(obj: _G, /, *args: _P.args, **kwargs: _P.kwargs) -> _R:
        with obj.lock:
            return function(obj, *args, **kwargs)

    return run


def state_without(obj: object, *names: str) -> dict[str, Any]:
    """A copy of ``obj.__dict__`` without ``names`` (the state to pickle; absent names pass).

    Args:
        obj: The object.
        *names: Attributes that are made anew when the state is loaded (locks, Pinocchio
            ``Data``, compiled functions, caches).

    Returns:
        The state dict.
    """
    state = dict(obj.__dict__)
    for name in names:
        state.pop(name, None)
    return state


def restore_state(obj: object, state: dict[str, Any]) -> None:
    """Set the attributes of an unpickled object from its state, one by one.

    What ``obj.__dict__.update(state)`` does, keeping the attributes inline (see the module
    docstring); ``object.__setattr__`` passes a frozen dataclass's guard.

    Args:
        obj: The object being unpickled.
        state: Attribute name → value.
    """
    for name, value in state.items():
        object.__setattr__(obj, name, value)


class cached_attribute(cached_property[_T]):  # noqa: N801 (named as the decorator it replaces)
    """``functools.cached_property`` that keeps the object's attributes inline.

    The value is computed on first read and stored as a plain attribute of the same name
    (``object.__setattr__``, also on a frozen dataclass), which later reads find first;
    ``cached_property`` stores it in ``obj.__dict__``, which CPython 3.11 then makes a real
    dict (see the module docstring). No lock: two threads reading it first at once may both
    compute it, from the same inputs, and keep either value.
    """

    def __get__(self, instance: object, owner: type[Any] | None = None) -> _T:  # type: ignore[override]
        """The stored value, or the computed one, stored (the descriptor itself on the class)."""
        if instance is None:
            return self  # type: ignore[return-value]
        value = self.func(instance)
        object.__setattr__(instance, self.attrname or self.func.__name__, value)
        return value
