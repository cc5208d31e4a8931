import pytest

from dualarm_vdc.core import lib


@pytest.fixture(scope="session")
def vd():
    return lib.load("d")


@pytest.fixture(scope="session")
def vf():
    return lib.load("f")
