"""Tests of semiflex_pin.exceptions: one base class, one subclass per kind of failure."""

from __future__ import annotations

import inspect

import pytest
from helpers import REFERENCE_URDF

import semiflex_pin as sf
from semiflex_pin import exceptions


def _errors():
    return [
        obj
        for _, obj in inspect.getmembers(exceptions, inspect.isclass)
        if issubclass(obj, Exception)
        and not issubclass(obj, Warning)
        and obj.__module__ == exceptions.__name__
    ]


def test_every_error_derives_from_the_base_and_is_exported():
    errors = _errors()
    assert len(errors) >= 10
    for cls in errors:
        assert issubclass(cls, sf.SemiflexError)
        assert getattr(sf, cls.__name__) is cls
        assert cls.__doc__
    assert set(exceptions.__all__) >= {c.__name__ for c in errors}


def test_value_errors_are_still_value_errors():
    assert issubclass(sf.ShapeError, ValueError)
    assert issubclass(sf.NonFiniteError, ValueError)
    assert issubclass(sf.MissingDependencyError, ImportError)


def test_unknown_name_error_message_is_not_quoted():
    assert str(sf.UnknownNameError("unknown link 'x'")) == "unknown link 'x'"


def test_warnings_are_user_warnings_and_exported():
    for cls in (sf.LinearizationWarning, sf.BeamRangeWarning):
        assert issubclass(cls, UserWarning)
        assert not issubclass(cls, sf.SemiflexError)
        assert cls.__name__ in exceptions.__all__ and cls.__name__ in sf.__all__
        assert getattr(sf, cls.__name__) is getattr(exceptions, cls.__name__)
    assert not issubclass(sf.BeamRangeWarning, sf.LinearizationWarning)


def test_ik_errors_carry_data_and_keep_their_message():
    plain = sf.UnreachableTargetError("target out of reach")
    assert str(plain) == "target out of reach" and plain.closest is None
    with_point = sf.UnreachableTargetError("target out of reach", closest=[0.9, 0, 0])
    assert str(with_point) == "target out of reach"
    assert with_point.closest.dtype == float and with_point.closest.tolist() == [0.9, 0.0, 0.0]
    plain = sf.ConvergenceError("no convergence")
    assert str(plain) == "no convergence" and plain.result is None
    marker = object()
    assert sf.ConvergenceError("no convergence", result=marker).result is marker


def test_unknown_name_errors_carry_the_name_and_the_candidates(arm):
    plain = sf.UnknownNameError("unknown link 'x'")
    assert plain.name is None and plain.candidates == ()
    with pytest.raises(sf.UnknownNameError) as info:
        arm.frame_id("nope")
    assert info.value.name == "nope"
    assert info.value.candidates == tuple(dict.fromkeys(arm.frame_names))
    assert (
        str(info.value) == f"unknown frame 'nope'; frames are: {', '.join(info.value.candidates)}"
    )
    links = ("world", "base_link", "link1", "link2", "tip")
    with pytest.raises(sf.UnknownNameError) as info:
        sf.extend_urdf(REFERENCE_URDF, flexible_links=["link3"])
    assert (info.value.name, info.value.candidates) == ("link3", links)
    with pytest.raises(sf.UnknownNameError) as info:
        sf.extend_urdf(REFERENCE_URDF, tip_frame="hand")
    assert (info.value.name, info.value.candidates) == ("hand", links)


def test_an_unknown_robot_names_the_closest_ones():
    pytest.importorskip("example_robot_data")
    from semiflex_pin.spec import robot_urdf

    with pytest.raises(sf.UnknownNameError) as info:
        robot_urdf("ur6")
    assert info.value.name == "ur6" and "ur5" in info.value.candidates
    assert f"closest: {', '.join(info.value.candidates)}" in str(info.value)
