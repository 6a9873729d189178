import pytest

from nnstab_sym.dynamics import derive
from nnstab_sym.platforms import get_platform


@pytest.fixture(scope="session")
def paper_model():
    return derive(get_platform("diffdrive"))
