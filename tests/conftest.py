"""Shared fixtures: models built once per session (they are immutable)."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

import pytest

from humoc.anthropometry import PROSTHETIC_SHANKS, preset
from humoc.dynamics import ModelFunctions
from humoc.model import build_gait_model, build_prosthetic_model, build_sts_model

# Every test run gets an empty compiled-derivative cache of its own, as on a clean machine, so
# that the solves (which use compiled node derivatives wherever the cache holds them all) do
# not depend on what the developer's cache holds; tests that need a cache set their own.
os.environ["HUMOC_CACHE"] = tempfile.mkdtemp(prefix="humoc-test-cache-")
atexit.register(shutil.rmtree, os.environ["HUMOC_CACHE"], ignore_errors=True)


@pytest.fixture(scope="session")
def gait_model():
    return build_gait_model(preset("adult-male-average"))


@pytest.fixture(scope="session")
def prosthetic_model():
    return build_prosthetic_model(
        preset("adult-female-prosthetic"), PROSTHETIC_SHANKS["transfem-gen1"]
    )


@pytest.fixture(scope="session")
def sts_model():
    return build_sts_model(preset("elderly-male-p50"))


@pytest.fixture(scope="session")
def all_models(gait_model, prosthetic_model, sts_model):
    return {"gait3d": gait_model, "prosthetic3d": prosthetic_model, "sts2d": sts_model}


@pytest.fixture(scope="session")
def functions(all_models):
    return {kind: ModelFunctions(model) for kind, model in all_models.items()}
