"""Shared test configuration: Hypothesis profiles and paths to shared inputs."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "default", deadline=None, suppress_health_check=[HealthCheck.too_slow], max_examples=60
)
settings.register_profile(
    "ci", deadline=None, suppress_health_check=[HealthCheck.too_slow], max_examples=60, derandomize=True
)
settings.load_profile("ci" if os.environ.get("CI") else "default")

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
# NNVERIFY_PEER_CASES: the peer cases elsewhere (e.g. from a git worktree of the repository)
PEER_CASES = Path(os.environ.get("NNVERIFY_PEER_CASES") or SHARED / "peer-cases" / "cddlib")


@pytest.fixture(scope="session")
def peer_cases() -> Path:
    if not PEER_CASES.is_dir():
        pytest.skip("shared/peer-cases not present beside the repository")
    return PEER_CASES
