"""The study's findings (DESIGN.md section 3), asserted from the experiments' own results."""

import csv
import math
import re

import numpy as np
import pytest

from visionfit import experiments
from visionfit.cli import main
from visionfit.errors import VisionfitError
from visionfit.experiments import invariance, noise
from visionfit.experiments._common import sample

INVARIANT = ("gander", "bookstein", "fitzgibbon", "geometric")
ALGEBRAIC = ("paton", "rosin", "gander", "bookstein", "fitzgibbon")
TRIALS = 80


@pytest.fixture(scope="module")
def report():
    """Every experiment, computed without writing (the noise sweep at two noise levels)."""
    return experiments.run("all", seed=0, sigmas=(0.05,), trials=TRIALS)


# --- invariance ----------------------------------------------------------------------------
def test_invariant_methods_give_the_same_ellipse_after_a_rigid_motion(report):
    data = report["invariance"].data
    for name in ("ptsinv1", "ptsinv2"):
        for m in INVARIANT:
            c = data[name][m]
            assert c["axes_change"] < 1e-6 and c["eccentricity_change"] < 1e-6, (name, m)
            assert c["centre_shift"] < 1e-6, (name, m)         # the moved fit maps back onto the first one


def test_paton_and_rosin_change_their_answer(report):
    data = report["invariance"].data
    for name in ("ptsinv1", "ptsinv2"):
        for m in ("paton", "rosin"):
            assert data[name][m]["axes_change"] > 0.01, (name, m)
    assert "of gander, bookstein, fitzgibbon and geometric unchanged" in report["invariance"].findings[0]
    assert "changes the semi-axes of paton and rosin" in report["invariance"].findings[0]


def test_invariance_sentence_follows_the_numbers(report):
    data = {s: {m: dict(c) for m, c in per.items()} for s, per in report["invariance"].data.items()}
    for s in data:
        data[s]["paton"].update(axes_change=0.0, eccentricity_change=0.0)
    sentence = invariance._finding(data)
    assert "of paton, gander, bookstein, fitzgibbon and geometric unchanged" in sentence
    assert "changes the semi-axes of rosin" in sentence


# --- specificity ---------------------------------------------------------------------------------
def test_ptsesp1_hyperbola_shaped_points(report):
    rows = report["specificity"].data["ptsesp1"]
    for m in ("paton", "rosin", "gander", "bookstein"):
        assert rows[m]["kind"] == "hyperbola", m
        assert rows[m]["rms"] < 0.5 * rows["fitzgibbon"]["rms"], m   # the hyperbola follows the points
    assert rows["fitzgibbon"]["kind"] == "ellipse"
    # "geometric forces an ellipse": visionfit says instead that no finite ellipse exists.
    assert rows["geometric"]["kind"] == "none" and rows["geometric"]["status"] == "unbounded"


def test_ptsesp2_very_elongated_points(report):
    rows = report["specificity"].data["ptsesp2"]
    assert rows["fitzgibbon"]["kind"] == "ellipse"
    for m in ("paton", "rosin", "gander", "bookstein"):
        assert rows[m]["kind"] == "hyperbola", m
    assert rows["geometric"]["status"] == "unbounded"                  # no good answer, and it says so
    sentence = report["specificity"].findings[0]
    assert sentence.count("paton, rosin, gander and bookstein return hyperbolas") == 2
    assert sentence.count("finds no finite ellipse (status unbounded)") == 2


# --- eccentricity -------------------------------------------------------------------------------
def test_ptsexcen1_thin_ellipse(report):
    rows = report["eccentricity"].data["ptsexcen1"]
    assert rows["rosin"]["kind"] == "hyperbola"
    others = [r["a"] for m, r in rows.items() if m != "fitzgibbon" and r["kind"] == "ellipse"]
    assert len(others) == 4
    assert rows["fitzgibbon"]["a"] < 0.75 * min(others)                # clearly shorter


def test_ptsexcen2_geometric_is_longer_and_closer_than_every_algebraic_fit(report):
    rows = report["eccentricity"].data["ptsexcen2"]
    geo = rows["geometric"]
    assert geo["status"] == "converged"
    for m in ALGEBRAIC:
        assert rows[m]["kind"] == "ellipse"
        assert geo["a"] > rows[m]["a"] and geo["eccentricity"] > rows[m]["eccentricity"], m
        assert geo["rms"] < rows[m]["rms"], m
    assert "more elongated and closer to the points than every algebraic fit" in report["eccentricity"].findings[0]


# --- noise ---------------------------------------------------------------------------------------
def test_reference_conics_are_the_studys_ellipses():
    for name, axes in (("ptsruido1a", (10, 4)), ("ptsruido2a", (12, 2))):
        ref = noise.reference(name)
        np.testing.assert_allclose(ref.semi_axes, axes, rtol=1e-12)
        pts = sample(name)                                  # the shipped exact points lie on it
        assert np.max(np.abs(ref.evaluate(pts))) < 1e-4 * abs(ref.coeffs[5])


def _at(report, name, sigma=noise.SIGMA):
    return report["noise"].data["sweep"][name][sigma]


def test_points_spread_around_the_ellipse_barely_move(report):
    for sigma in (0.05, 0.1):
        for m, s in _at(report, "ptsruido1a", sigma).items():
            assert s["ellipse_rate"] == 1.0, m
            assert s["median_rel_da"] < 0.01 and s["median_rel_db"] < 0.01, (sigma, m)
    single = report["noise"].data["single"]["ptsruido1a"]
    for m, r in single.items():
        assert abs(r["da"]) < 0.02 * 10 and abs(r["db"]) < 0.02 * 4, m


def test_high_curvature_end_is_far_harder_for_every_method(report):
    spread, curved = _at(report, "ptsruido1a"), _at(report, "ptsruido2a")
    for m in spread:
        assert curved[m]["median_rel_da"] > 10 * spread[m]["median_rel_da"], m


def test_paton_and_rosin_change_a_lot_on_the_high_curvature_end(report):
    per = _at(report, "ptsruido2a")
    for m in ("paton", "rosin"):
        assert per[m]["ellipse_rate"] < 0.8, m                 # hyperbolas in a good share of trials
        assert per[m]["more_elongated"] >= 0.8, m              # and consistently too elongated
        assert per[m]["median_abs_de"] > 1.5 * per["geometric"]["median_abs_de"], m


def test_fitzgibbon_is_less_elongated(report):
    for sigma, share in ((0.05, 0.4), (0.1, 0.2)):              # less elongated in >= 60%, >= 80% of trials
        s = _at(report, "ptsruido2a", sigma)["fitzgibbon"]
        assert s["ellipse_rate"] == 1.0
        assert s["more_elongated"] <= share, sigma
        assert s["median_de"] < 0 and s["mean_da"] < 0


def test_gander_and_bookstein_show_no_consistent_bias_over_many_seeds(report):
    # The study (one perturbation) saw them less elongated; over many seeds they are not.
    per = _at(report, "ptsruido2a")
    for m in ("gander", "bookstein"):
        assert 0.3 <= per[m]["more_elongated"] <= 0.7, m
        assert per[m]["ellipse_rate"] >= 0.8, m
        assert per[m]["median_abs_de"] < 0.7 * per["paton"]["median_abs_de"], m


def test_geometric_fit_stays_acceptable(report):
    per = _at(report, "ptsruido2a")
    geo = per["geometric"]
    assert geo["ellipse_rate"] >= 0.9
    assert 0.3 <= geo["more_elongated"] <= 0.7                 # unbiased
    # Near the best (over seeds it ranks first to third, within a quarter of the best) ...
    assert geo["median_abs_de"] <= 1.35 * min(s["median_abs_de"] for s in per.values())
    # ... and clearly better than the biased fits.
    assert geo["median_abs_de"] < 0.8 * per["fitzgibbon"]["median_abs_de"]
    assert geo["median_abs_de"] < 0.6 * min(per["paton"]["median_abs_de"], per["rosin"]["median_abs_de"])


def test_noise_sweep_reports_mean_and_spread(report):
    for name in ("ptsruido1a", "ptsruido2a"):
        for sigma, per in report["noise"].data["sweep"][name].items():
            for m, s in per.items():
                assert s["trials"] == TRIALS
                for key in ("mean_da", "sd_da", "mean_db", "sd_db", "mean_de", "sd_de", "iqr_de"):
                    assert math.isfinite(s[key]), (name, sigma, m, key)
                assert s["sd_da"] > 0


def test_noise_is_reproducible_from_the_seed():
    a = experiments.run("noise", seed=3, sigmas=(), trials=2)["noise"]
    b = experiments.run("noise", seed=3, sigmas=(), trials=2)["noise"]
    c = experiments.run("noise", seed=4, sigmas=(), trials=2)["noise"]
    assert [t.to_dict() for t in a.tables] == [t.to_dict() for t in b.tables]
    assert a.tables[0].to_dict() != c.tables[0].to_dict()
    assert "sigma 0.1 (seed 3)" in a.findings[0]


# --- outputs ----------------------------------------------------------------------------------------
def test_every_value_in_the_tables_is_truncated_to_four_decimals(report):
    for result in report.experiments.values():
        for table in result.tables:
            for row in table.text_rows():
                for value in row:
                    if re.fullmatch(r"-?\d+\.\d+", value):
                        assert len(value.split(".")[1]) == 4, (table.name, value)


def test_unknown_experiment_and_bad_options():
    with pytest.raises(VisionfitError, match="unknown experiment"):
        experiments.run("speed")
    with pytest.raises(VisionfitError, match="trials"):
        experiments.run("noise", trials=1)
    with pytest.raises(VisionfitError, match="sigma"):
        experiments.run("noise", sigma=-1)


def test_cli_writes_report_tables_and_figures(tmp_path, capsys):
    out = tmp_path / "exp"
    assert main(["experiments", "specificity", "-o", str(out), "--seed", "5"]) == 0
    printed = capsys.readouterr().out
    assert "report.md" in printed and "paton, rosin, gander and bookstein return hyperbolas" in printed
    text = (out / "report.md").read_text()
    links = re.findall(r"\]\(([^)#]+)\)", text)
    assert len([p for p in links if p.endswith(".png")]) == 14      # one per method and point set, plus overviews
    for link in links:
        assert (out / link).is_file(), link
        if link.endswith(".png"):
            assert (out / link).read_bytes()[:4] == b"\x89PNG"
    with open(out / "tables" / "specificity_ptsesp1.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["method"] for r in rows] == ["paton", "rosin", "gander", "bookstein", "fitzgibbon", "geometric"]
    assert rows[0]["kind"] == "hyperbola" and rows[5]["status"] == "unbounded"
    assert "| paton | hyperbola |" in text
    assert (out / "results.json").is_file()


def test_cli_errors_are_one_line(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["experiments", "invariance", "-o", str(blocker / "sub")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("visionfit: error:") and err.count("\n") == 1
    with pytest.raises(SystemExit) as exc:      # a usage error, in the option's own name
        main(["experiments", "noise", "--trials", "1", "-o", str(tmp_path / "n")])
    assert exc.value.code == 2 and "--trials" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["experiments", "nonsense"])
    assert exc.value.code == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_sweep_does_not_depend_on_workers_or_on_the_other_levels():
    serial = noise.sweep(sigmas=(0.1,), trials=3, seed=2, workers=1)
    parallel = noise.sweep(sigmas=(0.05, 0.1), trials=3, seed=2, workers=2)
    for name in serial:
        assert serial[name][0.1] == parallel[name][0.1]
    with pytest.raises(VisionfitError, match="workers"):
        experiments.run("noise", workers=0)
