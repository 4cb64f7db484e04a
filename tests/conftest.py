"""Test configuration: Hypothesis profiles.

``HYPOTHESIS_PROFILE=ci`` (what ``.ci/run`` sets) runs every property at the
example counts the issues ask for; the default ``dev`` profile runs a tenth of
them so the suite stays quick while developing. Property tests say how many
examples they need with :func:`examples`.
"""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "dev")
_SCALE = {"ci": 1.0, "dev": 0.1}.get(PROFILE, 1.0)

settings.register_profile(
    "ci", max_examples=200, deadline=None, derandomize=True, print_blob=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.register_profile(
    "dev", max_examples=50, deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.load_profile(PROFILE)


def examples(n: int) -> int:
    """``n`` examples under the ci profile, fewer under dev (at least 10)."""
    return max(10, int(n * _SCALE))
