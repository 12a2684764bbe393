"""Test-wide settings.  Hypothesis draws its examples from a seed fixed by each test
(``derandomize``), so that a test run is the same every time, on CI as here: a property
test that passes once passes always, and one that fails names the same example every time.
With ``DEEP_FUZZ`` (``tests/deep.py``) every property test draws at random instead, and the
fuzz tests draw that many times as many examples."""

from hypothesis import settings

from .deep import _factor

settings.register_profile("fixed", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile("fixed" if _factor() == 1 else "explore")
