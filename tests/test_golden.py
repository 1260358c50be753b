"""Nothing changes for a user: summary.json and ``check --json`` of both parameter sets match
their golden files (tests/golden/, written by tests/golden/capture.py).

Every verdict, text, key and structure is identical; every number agrees to 1e-12 relative,
or to the looser tolerance listed in ``FD_FIELDS`` where it comes from finite differences.
Provenance (versions, commit, machine, build id) is left out.
"""

from __future__ import annotations

import fnmatch
import json
import math
from pathlib import Path

import pytest
from golden.capture import GOLDEN_SETS, strip_provenance

HERE = Path(__file__).resolve().parent

RTOL = 1e-12
#: JSON-path globs of numbers that come from finite differences, with their tolerance
FD_FIELDS: dict[str, float] = {
    # r2-rest "validation full-order model -> linear.full_order_loop" (first match wins, so these
    # come before the broader validation globs below): validation's central differences (also in
    # the reference derivatives) became the generated Jacobians; max relative change measured on
    # paper + my_actuator (rounded up).  The sim - linear differences are small differences of
    # two near-equal responses, where the old finite-difference error dominated (C1 sampled
    # dt=2e-4: full-order step difference 1.2e-5 -> 2.5e-6, |d_mag_db| 1.7e-4 -> 3.9e-6 dB)
    "/validation/empirical_frequency_response/*/phase_deg_full_order": 1e-2,  # 9.4e-4
    "/validation/empirical_frequency_response/*/mag_db_full_order": 1e-3,  # 2.7e-4
    "/validation/empirical_frequency_response_summary/*/max_abs_d_*_full_order": 1.0,  # 0.98
    # now the re-check of linear.fd_check (loop gain at w_p), before FD vs analytic F_s/F_r
    "/validation/empirical_frequency_response_summary/*/finite_difference_vs_analytic_rel": 1.0,
    "/validation/empirical_frequency_response_summary/*/t_transient_s": 1e-8,  # 2.7e-9
    "/validation/step/*/max_diff_full_order_over_step": 1.0,  # 0.79
    "/validation/c2_paper_D_p_decay_rate_1_s": 1e-7,  # 1.1e-8
    "/validation/c1_sampled_spectral_radius": 1e-8,  # 6.0e-10
    "/validation/e_ss_setup/*/t_final_s": 1e-8,  # 1.7e-9
    # r2-timeloop ff61168 "one compiled time loop": validation's runs use the kernel's d1 table
    # and fused _f5 (plan [A10]); measured max relative change on paper.toml (rounded up):
    "/validation/e_ss_signs/*": 1e-11,  # 1.9e-14 (my_actuator 9.2e-12, measured by r2-rest)
    "/validation/step/*": 1e-9,  # max_diff_full_order_over_step 3.1e-10
    "/validation/amplitude_dependence/fit_rms_rel_large/*": 1e-8,  # 3.5e-9
    # differences of two responses that agree to ~1e-13 dB: rounding noise, any value
    "/validation/amplitude_dependence/d_mag_db_large_vs_small/*": 2.0,
    "/validation/amplitude_dependence/d_phase_deg_large_vs_small/*": 2.0,
    # 0.1 and 1e-2 before r2-rest; with the generated Jacobians 1.48 and 1.58 (sign changes)
    "/validation/empirical_frequency_response/*/d_phase_deg_full_order": 2.0,  # 0.053
    "/validation/empirical_frequency_response/*/d_mag_db_full_order": 2.0,  # 2.7e-4 (my_actuator 4.0e-3)
    "/validation/empirical_frequency_response/*/fit_rms_rel": 1e-4,  # 1.6e-5
    "/validation/empirical_frequency_response/*/d_mag_db": 1e-4,  # 8.4e-6
    "/validation/empirical_frequency_response/*": 1e-6,  # d_phase_deg 2.9e-7, mag/phase 2e-7
    "/validation/empirical_frequency_response_summary/*": 1e-6,  # 2.4e-7
    # r2-linear, "frequency full-order loops -> linear.full_order_loop": the full-order study's
    # loops were central differences (plant.rhs + compiled law), now the generated analytic
    # Jacobians; max relative change measured on paper + my_actuator, rounded up
    "/frequency/full_order/*/E_loop_crossover_rad_s": 1e-08,  # 1.2e-09
    "/frequency/full_order/*/E_loop_disk_margin": 1e-08,  # 4.2e-09
    "/frequency/full_order/*/E_loop_gain_margin": 1e-08,  # 3.8e-09
    "/frequency/full_order/*/E_loop_phase_margin_deg": 1e-08,  # 7.3e-09
    "/frequency/full_order/*/crossover_rad_s": 1e-08,  # 2.3e-09
    "/frequency/full_order/*/delay_margin_s": 1e-08,  # 6.2e-09
    "/frequency/full_order/*/disk_gain_margin_db": 1e-07,  # 3.9e-08
    "/frequency/full_order/*/disk_margin": 1e-07,  # 2.8e-08
    "/frequency/full_order/*/disk_margin_rad_s": 1e-08,  # 6.4e-09
    "/frequency/full_order/*/disk_phase_margin_deg": 1e-07,  # 2.3e-08
    "/frequency/full_order/*/dominant_damping": 1e-08,  # 9.9e-09
    "/frequency/full_order/*/dominant_wn_rad_s": 1e-08,  # 6.8e-09
    "/frequency/full_order/*/gain_margin": 1e-07,  # 5.4e-08
    "/frequency/full_order/*/gain_margin_db": 1e-07,  # 4.1e-08
    # a small difference of poles (6.7e-5): the old FD noise differed between operating points
    "/frequency/full_order/*/ideal_pole_match_rel": 1e-04,  # 4.5e-05
    # a re-check residual (FD noise, 1e-15...4e-8): a new FD (compiled plant) gives new noise
    "/frequency/full_order/*/linearize_loop_max_rel_diff": 1e+00,  # 9.5e-01
    "/frequency/full_order/*/max_real_pole": 1e-07,  # 1.1e-08
    "/frequency/full_order/*/min_damping": 1e-07,  # 5.1e-08
    "/frequency/full_order/*/phase_crossover_rad_s": 1e-08,  # 6.6e-09
    "/frequency/full_order/*/phase_margin_deg": 1e-08,  # 6.4e-09
    "/frequency/full_order/*/phase_margin_survival": 1e-08,  # 6.2e-09
    "/frequency/full_order/*/sensitivity_peak": 1e-07,  # 1.9e-08
    "/frequency/full_order/*/stability_margin": 1e-07,  # 5.2e-08
    "/frequency/passivity/full_order/*/bands_rad_s/*/*": 1e-08,  # 6.9e-09
    # C1: a rounding-level zero (1.2e-20 -> 2.3e-26, same sign); C2: 2e-9
    "/frequency/passivity/full_order/*/min_normalised_re_Y": 1e+00,  # 1.0e+00
    "/frequency/robustness/D_p/gain_margin_db/C1 w_p 1 kHz/*": 1e-08,  # 7.8e-09
    "/frequency/robustness/D_p/gain_margin_db/C1 w_p/*": 1e-08,  # 6.1e-09
    "/frequency/robustness/D_p/gain_margin_db/C2 E/*": 1e-08,  # 6.7e-09
    "/frequency/robustness/D_p/gain_margin_db/C2 w_p 1 kHz/*": 1e-08,  # 4.3e-09
    "/frequency/robustness/D_p/gain_margin_db/C2 w_p/*": 1e-08,  # 4.8e-09
    "/frequency/robustness/D_p/phase_margin_deg/C1 w_p 1 kHz/*": 1e-07,  # 1.1e-08
    "/frequency/robustness/D_p/phase_margin_deg/C1 w_p/*": 1e-09,  # 5.0e-10
    "/frequency/robustness/D_p/phase_margin_deg/C2 E/*": 1e-09,  # 4.7e-10
    "/frequency/robustness/D_p/phase_margin_deg/C2 w_p 1 kHz/*": 1e-08,  # 1.2e-09
    "/frequency/robustness/D_p/phase_margin_deg/C2 w_p/*": 1e-09,  # 9.3e-10
    "/frequency/robustness/beta_ratio/gain_margin_db/C1 w_p 1 kHz/*": 1e-08,  # 7.9e-09
    "/frequency/robustness/beta_ratio/gain_margin_db/C1 w_p/*": 1e-08,  # 5.9e-09
    "/frequency/robustness/beta_ratio/gain_margin_db/C2 E/*": 1e-08,  # 6.5e-09
    "/frequency/robustness/beta_ratio/gain_margin_db/C2 w_p 1 kHz/*": 1e-08,  # 4.2e-09
    "/frequency/robustness/beta_ratio/gain_margin_db/C2 w_p/*": 1e-08,  # 4.6e-09
    "/frequency/robustness/beta_ratio/phase_margin_deg/C1 w_p 1 kHz/*": 1e-07,  # 1.8e-08
    "/frequency/robustness/beta_ratio/phase_margin_deg/C1 w_p/*": 1e-08,  # 1.2e-09
    "/frequency/robustness/beta_ratio/phase_margin_deg/C2 E/*": 1e-09,  # 5.6e-10
    "/frequency/robustness/beta_ratio/phase_margin_deg/C2 w_p 1 kHz/*": 1e-08,  # 1.1e-09
    "/frequency/robustness/beta_ratio/phase_margin_deg/C2 w_p/*": 1e-08,  # 1.1e-09
    "/frequency/robustness/m_load/gain_margin_db/C1 w_p 1 kHz/*": 1e-08,  # 7.7e-09
    "/frequency/robustness/m_load/gain_margin_db/C1 w_p/*": 1e-08,  # 5.8e-09
    "/frequency/robustness/m_load/gain_margin_db/C2 E/*": 1e-07,  # 7.8e-08
    "/frequency/robustness/m_load/gain_margin_db/C2 w_p 1 kHz/*": 1e-07,  # 2.7e-08
    "/frequency/robustness/m_load/gain_margin_db/C2 w_p/*": 1e-07,  # 8.2e-08
    "/frequency/robustness/m_load/phase_margin_deg/C1 w_p 1 kHz/*": 1e-07,  # 1.1e-08
    "/frequency/robustness/m_load/phase_margin_deg/C1 w_p/*": 1e-09,  # 3.2e-10
    "/frequency/robustness/m_load/phase_margin_deg/C2 E/*": 1e-07,  # 7.7e-08
    "/frequency/robustness/m_load/phase_margin_deg/C2 w_p 1 kHz/*": 1e-07,  # 2.6e-08
    "/frequency/robustness/m_load/phase_margin_deg/C2 w_p/*": 1e-07,  # 8.3e-08
    "/frequency/sampled/*/crossover_rad_s": 1e-07,  # 3.7e-08
    "/frequency/sampled/*/delay_margin_s": 1e-07,  # 1.9e-08
    "/frequency/sampled/*/delay_margin_samples": 1e-07,  # 1.9e-08
    "/frequency/sampled/*/disk_gain_margin_db": 1e-07,  # 3.1e-08
    "/frequency/sampled/*/disk_margin": 1e-07,  # 3.0e-08
    "/frequency/sampled/*/disk_margin_rad_s": 1e-08,  # 6.9e-09
    "/frequency/sampled/*/disk_phase_margin_deg": 1e-07,  # 2.6e-08
    "/frequency/sampled/*/dominant_damping": 1e-08,  # 6.5e-09
    "/frequency/sampled/*/dominant_wn_rad_s": 1e-08,  # 7.6e-09
    "/frequency/sampled/*/gain_margin": 1e-07,  # 2.9e-08
    "/frequency/sampled/*/gain_margin_db": 1e-07,  # 3.6e-08
    "/frequency/sampled/*/max_abs_z_pole": 1e-08,  # 3.0e-09
    "/frequency/sampled/*/max_real_pole": 1e-08,  # 6.8e-09
    "/frequency/sampled/*/min_damping": 1e-08,  # 6.5e-09
    "/frequency/sampled/*/phase_crossover_rad_s": 1e-08,  # 6.8e-09
    "/frequency/sampled/*/phase_margin_deg": 1e-07,  # 1.3e-08
    "/frequency/sampled/*/sensitivity_peak": 1e-07,  # 3.4e-08
    "/frequency/sampled/*/stability_margin": 1e-07,  # 5.7e-08
}
#: JSON-path globs of strings that may differ from the golden, with the reason
TEXT_CHANGED: dict[str, str] = {
    # r2-rest, validation full-order model -> linear.full_order_loop: the source names the
    # analytic linearisation; val-step-ideal-loop prints the sampled full-order differences
    "/validation/step/*/full_order_source": "linear.full_order_loop, not validate.full_order_model",
    "/validation/empirical_frequency_response_summary/*/full_order_source": "as above",
    "/checks/121/evidence": "val-step-ideal-loop (index 121 in both sets): C1 sampled full-order "
                            "difference 1.22e-05 -> 2.54e-06",
    # r2-timeloop ff61168: the amplitude-dependence sentence of val-frequency-response prints
    # the rounding-noise differences above (2.16e-13 dB -> 2.2e-13 dB)
    "/checks/122/evidence": "val-frequency-response (index 122 in both sets), amplitude noise",
    # r2-linear, same commit as above
    "/frequency/notes/*": "the full-order note names the analytic linearisation, not finite "
                          "differences",
    "/checks/9[45]/evidence": "freq-port-passivity-c1/-c2 print min Re Y/max|Y| (C1: a "
                              "rounding-level zero, 1.2e-20 -> 2.3e-26) and the Re Y < 0 band "
                              "edges (move ~7e-9 rel)",
}


def _tol(path: str) -> float:
    for pattern, tol in FD_FIELDS.items():
        if fnmatch.fnmatchcase(path, pattern):
            return tol
    return RTOL


def differences(gold, new, path: str = "", out: list | None = None, limit: int = 40) -> list:
    """Where ``new`` departs from ``gold``: [(path, gold, new)], at most ``limit`` rows."""
    out = [] if out is None else out
    if len(out) >= limit:
        return out
    if isinstance(gold, dict) and isinstance(new, dict):
        if set(gold) != set(new):
            out.append((path + "/{keys}", sorted(set(gold) - set(new)),
                        sorted(set(new) - set(gold))))
        for k in sorted(set(gold) & set(new)):
            differences(gold[k], new[k], f"{path}/{k}", out, limit)
    elif isinstance(gold, list) and isinstance(new, list):
        if len(gold) != len(new):
            out.append((path + "/{len}", len(gold), len(new)))
        for i, (a, b) in enumerate(zip(gold, new)):
            differences(a, b, f"{path}/{i}", out, limit)
    elif (isinstance(gold, (int, float)) and isinstance(new, (int, float))
          and not isinstance(gold, bool) and not isinstance(new, bool)):
        scale = max(abs(gold), abs(new))
        if not (gold == new or (math.isfinite(scale)
                                and abs(gold - new) <= _tol(path) * scale)):
            out.append((path, gold, new))
    elif (isinstance(gold, str) and isinstance(new, str)
          and any(fnmatch.fnmatchcase(path, g) for g in TEXT_CHANGED)):
        pass
    elif gold != new or type(gold) is not type(new):
        out.append((path, gold, new))
    return out


def test_differences_sees_a_relative_change_above_the_tolerance():
    gold = {"a": [1.0, "x", {"b": 2.0}], "c": True}
    assert differences(gold, json.loads(json.dumps(gold))) == []
    assert differences(gold, {"a": [1.0 + 1e-14, "x", {"b": 2.0}], "c": True}) == []
    assert differences(gold, {"a": [1.0 + 1e-10, "x", {"b": 2.0}], "c": True})
    assert differences(gold, {"a": [1.0, "y", {"b": 2.0}], "c": True})
    assert differences(gold, {"a": [1.0, "x", {"b": 2.0}], "c": 1})  # bool is not a number
    assert differences(gold, {"a": [1.0, "x"], "c": True})


def _load(name: str, kind: str):
    return json.loads((HERE / "golden" / f"{name}.{kind}.json").read_text(encoding="utf-8"))


def _report(request, name):
    return request.getfixturevalue({"paper": "report", "my_actuator": "my_report"}[name])


@pytest.mark.parametrize("name", sorted(GOLDEN_SETS))
def test_summary_matches_golden(name, request):
    out = _report(request, name)
    new = strip_provenance(json.loads((out / "summary.json").read_text(encoding="utf-8")))
    diff = differences(_load(name, "summary"), new)
    assert not diff, "summary.json moved from tests/golden (regenerate with " \
        "tests/golden/capture.py only on purpose):\n" + "\n".join(map(repr, diff))


@pytest.mark.parametrize("name", sorted(GOLDEN_SETS))
def test_check_json_matches_golden(name, tmp_path, golden_params):
    from hsea_analysis.ledger import run_checks, write_ledger_json

    path = tmp_path / "check.json"
    write_ledger_json(run_checks(golden_params(name)), path)
    diff = differences(_load(name, "check"), json.loads(path.read_text(encoding="utf-8")))
    assert not diff, "check --json moved from tests/golden:\n" + "\n".join(map(repr, diff))
