"""The report's evidence line when the closing scan met a scenario whose loop is unstable
(LAPACK, where the mode-1 continuation gave up): its ζ₁ is −inf in the scan and null in
tuning.json, and the study's report crashed formatting it (set-up B's identified design,
exit 3)."""

from ribbonopt.report.design_report import _evidence_text


def test_an_unconverged_closing_scan_is_said_not_formatted():
    ev = {"count": 312, "method": "densest groups", "worst_zeta1": None, "shortfall_pp": None}
    text = _evidence_text(ev, {"count": 200})
    assert "unstable" in text and "not computed" in text and "VIOLATED" in text


def test_a_converged_closing_scan_gives_its_worst_and_shortfall():
    ev = {"count": 312, "method": "densest groups", "worst_zeta1": 0.0474, "shortfall_pp": 0.02}
    text = _evidence_text(ev, {"count": 200})
    assert "4.74 %" in text and "0.020 pp below" in text
    assert "nowhere below" in _evidence_text(dict(ev, shortfall_pp=0), None)
