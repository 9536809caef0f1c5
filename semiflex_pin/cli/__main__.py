"""``python -m semiflex_pin.cli``: the ``semiflex`` command."""

from .parser import main

raise SystemExit(main())
