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
  made anew when it is loaded, so that a copy gives the bits of the original.

It imports nothing of the package.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from functools import wraps
from typing import Any, Concatenate, ParamSpec, Protocol, TypeVar

__all__ = ["Guarded", "locked", "new_lock", "state_without"]

_P = ParamSpec("_P")
_R = TypeVar("_R")


class Guarded(Protocol):
    """An object whose scratch state its :attr:`lock` guards."""

    @property
    def lock(self) -> threading.RLock:
        """The lock held while the object's scratch state is in use."""
        ...


_G = TypeVar("_G", bound=Guarded)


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
