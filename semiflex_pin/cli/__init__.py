"""The ``semiflex`` command line: one subcommand per job, errors as exit code 2.

:mod:`.parser` builds the parser (:func:`build_parser`) and runs it (:func:`main`, the
console script); :mod:`.options` holds what the commands share (the arm options, the
parser class); one module per group of commands: :mod:`.kinematics` (``fk``, ``extend``,
``compensate``, ``map``), :mod:`.paper` (``verify-paper``, ``reproduce``), :mod:`.view`,
:mod:`.dynamics` (``modes``, ``simulate``) and :mod:`.bench`.
"""

from .kinematics import SAMPLE_DEFLECTION
from .options import NEGATIVE_NUMBER, arm_spec
from .parser import build_parser, main

__all__ = ["NEGATIVE_NUMBER", "SAMPLE_DEFLECTION", "arm_spec", "build_parser", "main"]
