"""The summary printed at the end of ``eomopt reproduce``."""

from eomopt.report.headline import headline


def test_headline_has_one_line_per_motion_and_flags_negative_forces(kim):
    """Six motion lines; Table 4's elevation set is flagged, every motion needs 3 muscles."""
    text = headline(kim)
    lines = {line.split()[0]: line for line in text.splitlines()[2:]}
    assert set(lines) == {"elevation", "depression", "extorsion", "intorsion", "adduction", "abduction"}
    assert "LR+SR+IO NEGATIVE" in lines["elevation"] and "MR+IR+SO ok" in lines["depression"]
    assert all(" 3  " in line for line in lines.values())
