"""The built-in platforms' stated tracking laws as platform files write them (model/platform_laws.py)."""

import tomllib

from nnstab_sym.model.platform_file import dumps, parse_platform
from nnstab_sym.model.platforms import get_platform


def test_the_omni_law_is_written_and_read_back():
    back = parse_platform(tomllib.loads(dumps(get_platform("omni"))), "omni.toml")
    assert back.tracking_law == get_platform("omni").tracking_law


def test_the_tricycle_law_reads_what_a_file_cannot_name_and_is_left_out_with_a_comment():
    text = dumps(get_platform("tricycle"))
    assert "\n# tracking_law: not written (it reads \\dot{\\omega}_r, \\dot{v}_r," in text
    assert "\ntracking_law =" not in text
    assert parse_platform(tomllib.loads(text), "tricycle.toml").tracking_law is None
