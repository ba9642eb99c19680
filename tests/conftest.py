"""Shared test settings: hypothesis runs derandomized, so every run draws the same cases."""

from hypothesis import HealthCheck, settings

settings.register_profile(
    "formation",
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("formation")
