"""Refusals before damage and resume checks of the study CLIs, each with its exact message."""
from __future__ import annotations

import json
import pathlib

import numpy as np
import pyarrow.parquet as pq
import pytest

from trident_sim.studies import common, engine, sweep
from trident_sim.studies.engine import LocalExecutor, run_study

VARY = ['--vary', 'L=0.16:0.2:0.02', '--vary', 'gamma_max=50:70:20',
        '--vary', 'omega_c=1500,3000']
QUIET = ['--no-plots', '--quiet', '--workers', '1']


def files(out: pathlib.Path) -> dict[str, bytes]:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob('*'))
            if p.is_file()}


@pytest.fixture(scope='module')
def finished(tmp_path_factory) -> pathlib.Path:
    """A finished 12-point study (6 chunks), with its CSV and a plot."""
    out = tmp_path_factory.mktemp('finished')
    assert sweep.main([*VARY, '--chunk-size', '2', '--out', str(out), '--quiet',
                       '--workers', '1', '--plot', 'omega_c,L']) == 0
    return out


@pytest.fixture
def old(finished, tmp_path) -> pathlib.Path:
    """A copy of the finished study, free to be damaged."""
    out = tmp_path / 'old'
    for name, data in files(finished).items():
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_bytes(data)
    return out


@pytest.mark.parametrize(('flags', 'message'), [
    (['--vary', 'gamma_max=10:170:0.005', '--vary', 'omega_c=100:16100:0.5'],
     'refusing a study of 1024064001 points in 4000251 chunks: about '
     f'{engine._duration(1024064001 * engine.SECONDS_PER_POINT)} on 1 worker'),
    (['--vary', 'L=0.05:0.5:0.0002', '--vary', 'c_y=0:4.6:0.002'],
     'refusing a study of 4558004880 points in 20718204 chunks'),
])
def test_a_huge_study_is_refused_with_its_figures_and_the_old_one_is_kept(
        flags, message, old, capsys):
    before = files(old)
    assert sweep.main([*flags, '--out', str(old), '--overwrite', *QUIET]) == 1
    err = capsys.readouterr().err
    assert message in err
    assert 'points (limit 10000000); ' in err
    assert 'Nothing was written; give --yes to run it anyway, or a coarser --vary' in err
    assert files(old) == before


def test_yes_runs_a_study_over_the_limits(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(engine.LIMITS, 'points', 10)
    assert sweep.main([*VARY, '--out', str(tmp_path / 'a'), *QUIET]) == 1
    assert 'refusing a study of 12 points in 3 chunks: about 0 s on 1 worker' in \
        capsys.readouterr().err
    assert not (tmp_path / 'a').exists()
    assert sweep.main([*VARY, '--out', str(tmp_path / 'a'), '--yes', *QUIET]) == 0
    assert len(engine.load_results(tmp_path / 'a')[1]) == 12


def test_a_new_study_into_a_non_empty_out_is_refused_unless_overwrite(old, capsys):
    before = files(old)
    assert sweep.main(['--vary', 'gamma_max=50', '--vary', 'omega_c=1500', '--out', str(old),
                       *QUIET]) == 1
    assert f'sweep: --out {old} is not empty (6 entries: results, sweep.csv, ' \
        f'sweep_apex_dx.png, sweep_apex_dy.png, ...); give --overwrite to replace the study ' \
        f'in it, --resume {old} to finish it, or another --out' in capsys.readouterr().err
    assert files(old) == before
    (old / 'notes.txt').write_text('mine')
    assert sweep.main(['--vary', 'gamma_max=50', '--vary', 'omega_c=1500', '--out', str(old),
                       '--overwrite', *QUIET]) == 0
    out = capsys.readouterr().out
    assert f'--overwrite: removed the old study in {old}: results/ (7 files), sweep.csv, ' \
        'sweep_apex_dx.png, sweep_apex_dy.png, sweep_efficiency.png, ' \
        'sweep_vertical_to_lateral.png' in out
    # the new study alone: one point, no plots of the old one, the user's own file kept
    assert sorted(files(old)) == ['notes.txt', 'results/_common_metadata',
                                  'results/part-000000.parquet', 'sweep.csv']
    assert len(engine.load_results(old)[1]) == 1


def test_the_library_refuses_to_delete_an_old_study_unless_told(old):
    with pytest.raises(engine.StudyError, match='is not empty'):
        run_study(sweep.study_from_args(sweep.build_parser().parse_args(VARY)), old,
                  LocalExecutor(1))
    assert len(engine.load_results(old)[1]) == 12


def test_resume_alone_finishes_the_study(old, capsys):
    (old / engine.RESULTS / 'part-000003.parquet').unlink()
    assert sweep.main(['--resume', str(old), *QUIET]) == 0
    out = capsys.readouterr().out
    assert f'sweep: resuming {old} (its stored study)' in out
    assert 'computed 1 chunks (5 already done)' in out


def test_resume_with_the_same_flags_finishes_the_study(old, capsys):
    (old / engine.RESULTS / 'part-000003.parquet').unlink()
    assert sweep.main(['--resume', str(old), *VARY, *QUIET]) == 0
    out = capsys.readouterr().out
    assert f'sweep: resuming {old} (the flags --vary describe its study)' in out
    assert 'computed 1 chunks (5 already done)' in out


@pytest.mark.parametrize(('flags', 'message'), [
    (['--vary', 'gamma_max=10:20:5', '--chunk-size', '8'],
     'holds another study: axis L is varied in the stored study, not in the flags; axis '
     'gamma_max: stored 50, 70 deg, flags 10, 15, 20 deg; axis omega_c: stored 1500, 3000 '
     'deg/s, flags 70..3850 deg/s (55 values); chunk_size: stored 2, flags 8 (resume it with '
     '--resume alone, or use another --out)'),
    ([*VARY, '--kp', '2'], 'holds another study: robot 75:1 kp: stored 1.0, flags 2.0'),
    ([*VARY, '--no-drag'], 'holds another study: drag: stored True, flags False'),
])
def test_resume_with_other_study_flags_is_refused_naming_the_difference(
        flags, message, old, capsys):
    before = files(old)
    assert sweep.main(['--resume', str(old), *flags, *QUIET]) == 2
    assert f'sweep: {old} {message}' in capsys.readouterr().err
    assert files(old) == before


def test_resume_into_another_out_is_refused(old, tmp_path, capsys):
    assert sweep.main(['--resume', str(old), '--out', str(tmp_path / 'other'), *QUIET]) == 2
    assert f'sweep: --resume {old} with --out {tmp_path / "other"}: a study is finished in ' \
        'its own directory (drop --out)' in capsys.readouterr().err
    assert not (tmp_path / 'other').exists()


def test_resume_of_another_model_version_is_refused(old, capsys):
    meta = old / engine.RESULTS / '_common_metadata'
    schema = pq.read_schema(meta)
    desc = json.loads(schema.metadata[engine.META_KEY])
    desc['model_version'] = '0123456789abcdef'
    pq.write_metadata(schema.with_metadata({engine.META_KEY: json.dumps(desc).encode()}), meta)
    (old / engine.RESULTS / 'part-000003.parquet').unlink()
    assert sweep.main(['--resume', str(old), *QUIET]) == 2
    assert f'sweep: {old} was computed by model version 0123456789abcdef, this trident_sim ' \
        f"is {engine.model_version()}: resuming would mix two models' results (start a new " \
        'study with another --out)' in capsys.readouterr().err
    assert not (old / engine.RESULTS / 'part-000003.parquet').exists()


def test_resume_of_a_study_with_nothing_written_is_refused(tmp_path, capsys):
    (tmp_path / 'empty').mkdir()
    assert sweep.main(['--resume', str(tmp_path / 'empty'), *QUIET]) == 2
    assert f'sweep: {tmp_path / "empty"} holds no study (nothing was written; no ' \
        'results/_common_metadata): start it again without --resume' in \
        capsys.readouterr().err


def test_an_interrupt_before_the_first_chunk_says_there_is_nothing_to_resume(
        tmp_path, monkeypatch, capsys):
    class Interrupted(common.ProgressBar):
        def __call__(self, done: int, total: int) -> None:
            raise KeyboardInterrupt
    monkeypatch.setattr(common, 'ProgressBar', Interrupted)
    assert sweep.main([*VARY, '--out', str(tmp_path / 'e1'), *QUIET]) == 130
    assert 'sweep: interrupted before the first chunk was written; nothing to resume: run ' \
        'the same command again' in capsys.readouterr().err


@pytest.mark.parametrize('value', ['0', '-3', 'two'])
def test_workers_must_be_a_positive_integer(value, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        sweep.main([*VARY, '--workers', value, '--out', str(tmp_path)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert 'argument --workers: ' in err and ('must be >= 1' in err or 'not an integer' in err)
    with pytest.raises(engine.StudyError, match='--workers 0: must be >= 1'):
        LocalExecutor(0)


def test_small_grids_are_cut_so_that_every_worker_gets_two_chunks():
    paper = sweep.study_from_args(sweep.build_parser().parse_args([]))
    assert paper.n_points == 880
    assert engine.chunk_size_for(paper, 2) == 220  # 4 chunks on 2 workers
    assert engine.chunk_size_for(paper, 8) == 55  # 16 chunks on 8 workers
    small = sweep.study_from_args(sweep.build_parser().parse_args(
        ['--gamma-step', '5', '--omega-max', '1120']))
    assert small.n_points == 256 and engine.chunk_size_for(small, 2) == 64
    # many robots: the chunk size stays at the cap
    big = sweep.study_from_args(sweep.build_parser().parse_args(['--vary', 'L=0.1:0.2:0.01']))
    assert engine.chunk_size_for(big, 2) == 256
    sizes = [big.chunk_points(i) for i in range(big.n_chunks)]
    assert sum(sizes) == big.n_points and max(sizes) - min(sizes) <= 1
    assert np.array_equal(np.concatenate([big.chunk(i).points for i in range(4)]),
                          np.arange(4 * 220))


def test_a_format_1_study_is_resumed_with_its_interleaved_chunks():
    study = sweep.study_from_args(sweep.build_parser().parse_args([*VARY, '--chunk-size', '2']))
    desc = study.describe()
    assert desc['format'] == engine.FORMAT == 2
    assert list(study.chunk(1).points) == [2, 3]  # contiguous
    old = engine.Study.load({**desc, 'format': 1})
    assert old.interleaved and old.describe()['format'] == 1
    assert list(old.chunk(0).points) == [0, 2] and list(old.chunk(1).points) == [1, 3]
    assert [old.chunk_points(i) for i in range(old.n_chunks)] == [2] * 6
    assert engine.differences(desc, old.describe()) == ['format: stored 2, flags 1']
    with pytest.raises(engine.StudyError, match='study format 3 is not 1 or 2'):
        engine.Study.load({**desc, 'format': 3})
