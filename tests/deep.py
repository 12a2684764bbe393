"""Deeper property runs on demand.  ``DEEP_FUZZ=N`` in the environment multiplies the examples
of the emulator's fuzz and bit-exact property tests by N and draws them at random (and every
other property test draws at random too: tests/conftest.py); without it they keep their fixed
(derandomized) examples, so the default run is the same every time::

    DEEP_FUZZ=10 .venv/bin/python -m pytest -n 2 tests/conformance/test_fuzz.py \\
        tests/firmware/test_servo_law.py tests/firmware/test_can_config.py

(A run at 8x found the SDO server's abort handling and three test assumptions that the fixed
examples never met.)"""

from __future__ import annotations

import os

from hypothesis import settings


def _factor() -> int:
    text = os.environ.get("DEEP_FUZZ", "").strip()
    if not text:
        return 1
    try:
        factor = int(text)
    except ValueError:
        factor = 0
    if factor < 1:
        raise ValueError(f"DEEP_FUZZ={text!r}: give a whole number >= 1 (the factor on the "
                         "examples)")
    return factor


def fuzz_settings(max_examples: int, **kwargs) -> settings:
    """``settings`` with ``max_examples`` fixed examples, or ``DEEP_FUZZ`` times as many random
    ones."""
    factor = _factor()
    return settings(max_examples=max_examples * factor, derandomize=factor == 1, **kwargs)
