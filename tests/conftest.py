import os

from hypothesis import HealthCheck, settings

# CI runs derandomised so that a failure reproduces exactly; locally hypothesis explores.
settings.register_profile("ci", derandomize=True, max_examples=30, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", max_examples=30, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
# the long fuzzing run (`make fuzz`, tests/test_fuzz.py): many more examples, explored
# afresh each run; tests/test_fuzz.py scales its per-test counts from max_examples
settings.register_profile("fuzz", max_examples=1000, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
# HYPOTHESIS_PROFILE=ci|dev|fuzz picks a profile; otherwise CI gets "ci", a desk "dev"
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE") or ("ci" if os.environ.get("CI") else "dev"))
