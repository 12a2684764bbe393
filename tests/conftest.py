"""Test-wide settings.  Hypothesis draws its examples from a seed fixed by each test
(``derandomize``), so that a test run is the same every time, on CI as here: a property
test that passes once passes always, and one that fails names the same example every time.
Random exploration is on demand, with ``DEEP_FUZZ`` (``tests/deep.py``)."""

from hypothesis import settings

settings.register_profile("fixed", derandomize=True)
settings.load_profile("fixed")
