"""Shared fixtures: every test runs in a known Mitsuba variant with phongvsphys's plugins."""

import phongvsphys  # first: picks a libLLVM that does not abort drjit

import pytest


@pytest.fixture(autouse=True)
def llvm_variant():
    """Tests run in ``llvm_ad_rgb`` unless they switch variant themselves."""
    return phongvsphys.set_variant("llvm_ad_rgb")
