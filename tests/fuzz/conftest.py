"""Hypothesis profiles for the fuzz tests.

``ci`` (the default, part of the suite): a few dozen examples per format,
seconds in all.  ``long``: thousands, for a search before a release::

    MORPHPLAYER_FUZZ=long python -m pytest tests/fuzz -q

(``--hypothesis-profile=long`` works as well; ``MORPHPLAYER_FUZZ_EXAMPLES=N``
sets the long profile's count).  ``derandomize`` keeps the CI
profile reproducible; the long one explores.
"""
import os

try:
    from hypothesis import HealthCheck, settings
except ImportError:   # the regression tests run without hypothesis
    settings = None

if settings is not None:
    common = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                                         HealthCheck.function_scoped_fixture])
    settings.register_profile("ci", max_examples=25, derandomize=True, **common)
    settings.register_profile("long", max_examples=int(os.environ.get("MORPHPLAYER_FUZZ_EXAMPLES", 3000)), **common)
    settings.load_profile(os.environ.get("MORPHPLAYER_FUZZ", "ci"))
