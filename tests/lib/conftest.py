"""Fixtures shared by the library's tests."""

import pytest

from mcsensors import datasets, gnss


@pytest.fixture(scope="session")
def obs3():
    """The real TLSE hour (RINEX 3 mixed observations), read once for every GNSS test module."""
    return gnss.read_rinex_obs(datasets.load_tlse_2022().obs)


@pytest.fixture(scope="session")
def nav3():
    """The day's mixed broadcast navigation file of TLSE, read once."""
    return gnss.read_rinex_nav(datasets.load_tlse_2022().nav)
