"""Batch runner (the real Plant + the controller, no DDS): adaptation lowers the error over cycles, and
the two open points of the paper settle as docs/controller.md says (short runs)."""
import math
from pathlib import Path

import pytest
from wdm_experiments import batch_cli
from wdm_experiments.catalog import experiment_files  # the experiments' params files (test input)

from wdm_core import batch


def _values(name, **ctl):
    files = experiment_files(name)
    return batch.merged_params(files, 'plant_sim'), batch.merged_params(files, 'adaptive_controller', ctl)


def _rms(name, cycles=3, **ctl):
    plant, values = _values(name, **ctl)
    res = batch.run(plant, values, cycles=cycles, keep_rows=False)
    return [c.rms_deg for c in res.cycles if not math.isnan(c.rms_deg)], res


def test_adaptation_lowers_tracking_error_over_cycles():
    rms, res = _rms('delta_adaptive', cycles=4)
    assert rms[1] < rms[0] and rms[2] < rms[1] and rms[3] < rms[2], rms
    assert rms[3] < 0.8 * rms[0], rms
    assert any(b != 0.0 for b in res.estimates['beta'])


def test_without_adaptation_offset_and_amplitude_error_stay():
    rms, res = _rms('delta_nonadaptive', cycles=2)
    assert rms[0] > 1.0 and rms[1] == pytest.approx(rms[0], rel=0.02), rms
    assert res.estimates['beta'] == [0.0] * 4


def test_printed_update_signs_drive_the_error_up():
    rms, _ = _rms('delta_adaptive', cycles=4, update_sign='paper')
    assert rms[3] > rms[0], rms


def test_literal_pd_form_is_worse_than_inertia_scaled():
    literal, _ = _rms('delta_nonadaptive', cycles=1, pd_form='literal')
    scaled, _ = _rms('delta_nonadaptive', cycles=1)
    assert not literal or literal[0] > 3.0 * scaled[0], (literal, scaled)


def test_deterministic():
    plant, values = _values('delta_adaptive')
    a = batch.run(plant, values, duration=5.0)
    b = batch.run(plant, values, duration=5.0)
    assert a.rows == b.rows and len(a.rows) == int(5.0 * 61.03) + 1


def test_cli_writes_results(tmp_path, capsys):
    assert batch_cli.main(['--experiment', 'delta_adaptive', '--duration', '3', '--out', str(tmp_path)]) == 0
    assert (tmp_path / 'steps.csv').is_file() and (tmp_path / 'summary.json').is_file()
    assert 'steady-state rms' in capsys.readouterr().out
    assert batch_cli.main(['--experiment', 'nope']) == 2


def test_summary_of_a_recording_matches_the_run_it_recorded():
    """The per-cycle summary of a recorded run (the streams wdm_bags' summary reads from the bag) equals the
    batch runner's own: per-cycle RMS, updates, saturated steps, steady state."""
    from wdm_core import batch as _batch
    cfg = Path(__file__).resolve().parents[2] / 'wdm_controller' / 'config'
    plant_cfg = Path(__file__).resolve().parents[2] / 'wdm_plant_sim' / 'config' / 'plant_sim.yaml'
    files = [str(plant_cfg), str(cfg / 'adaptive_controller.yaml'),
             str(cfg.parents[1] / 'wdm_experiments' / 'config' / 'delta_adaptive.yaml')]
    res = _batch.run(_batch.merged_params(files, 'plant_sim'),
                     _batch.merged_params(files, 'adaptive_controller'), duration=2 * 16.7)
    from wdm_core import basis
    labels = basis.labels(res.basis)
    assert labels == ('beta_gravity', 'beta_stiffness', 'beta_damping', 'beta_stiffness_nl')
    rec = _batch.summarize_steps(
        [(r['stamp_ns'], r['e'], r['cycle']) for r in res.rows],
        [(r['stamp_ns'], [r[c] for c in labels], r['inertia_ratio']) for r in res.rows],
        [r['stamp_ns'] for r in res.rows if r['saturated']], 16.7, res.basis)
    assert [c.cycle for c in rec.cycles] == [c.cycle for c in res.cycles]
    for mine, theirs in zip(rec.cycles, res.cycles):
        assert mine.updates == theirs.updates > 0
        assert mine.saturated == theirs.saturated
        if theirs.rms_deg == theirs.rms_deg:
            assert abs(mine.rms_deg - theirs.rms_deg) < 1e-9
        assert mine.beta == pytest.approx(theirs.beta, abs=1e-12)
    assert rec.basis == res.basis and rec.estimates['basis'] == list(res.basis)
    assert rec.steady_state() == pytest.approx(res.steady_state(), abs=1e-9)
