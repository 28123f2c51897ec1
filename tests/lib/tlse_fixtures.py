"""The real TLSE hour, read for the GNSS test modules (imported by each: a conftest's fixtures go missing
when pytest is given files of several directories out of order)."""

import pytest

from mcsensors import datasets, gnss


@pytest.fixture(scope="module")
def obs3():
    """The real TLSE hour (RINEX 3 mixed observations), read once per test module."""
    return gnss.read_rinex_obs(datasets.load_tlse_2022().obs)


@pytest.fixture(scope="module")
def nav3():
    """The day's mixed broadcast navigation file of TLSE, read once per test module."""
    return gnss.read_rinex_nav(datasets.load_tlse_2022().nav)
