import pytest

from nnstab_sym.model.dynamics import derive
from nnstab_sym.model.platforms import get_platform


@pytest.fixture(scope="session")
def paper_model():
    return derive(get_platform("diffdrive"))
