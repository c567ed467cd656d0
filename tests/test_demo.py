"""`mechgen demo`'s list of studies."""
from runtime.commands.demo import STUDIES, _stem


def test_demo_studies_write_distinct_files():
    """Every study of `mechgen demo` writes its own JSON (two ik --all studies once shared one name)."""
    stems = [_stem(argv) for _, argv in STUDIES]
    assert len(set(stems)) == len(stems), stems
    assert "ik_toz2017_offset_wrist_all_pose" in stems and "ik_toz2017_offset_wrist_all_random" in stems
