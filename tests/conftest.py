"""Test-session set-up shared by every test module, and the fixtures several modules use: the
short test path, the overrides of a tiny training run, a child process that pauses itself at a
given row of its run's metrics.csv, and the check of a rerun against a shipped model's recorded
trials. Also the quick tier (tests marked ``slow``, :data:`SLOW`) and ``--strict-skips``."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import pytest
import torch

# torch 2.13.0 (CPU build) on the development machine: in about 1 process in 10 the first
# torch.exp call of the process returns float32 values off by up to 1.5e-4 relative (half the
# elements of a 3000-element tensor), and every later call is exact (checked against float64,
# 2026-12-15). The log-probability test compares with 1e-4 tolerance and met that first call;
# one warm-up call here keeps the torch quirk out of the comparisons of our own formulas.
torch.exp(torch.zeros(64))

ROOT = Path(__file__).resolve().parents[1]

#: How long a test waits for a child process: generous, since a loaded machine starts Python
#: and torch slowly. Only a hung child ever waits this long; no test's outcome depends on it.
PATIENCE_S = 600

# ---------------------------------------------------------------- the quick tier

#: Tests left out of the quick tier (``make check``: ``pytest -m "not slow"``), marked ``slow``
#: here in one place: real-process fault tests, make targets, and every test of 0.7 s or more on
#: the idle 2-core development machine (``pytest -m "not slow" --durations=0``, setup included,
#: all parametrisations summed), so that ``make check`` stays within 90 s. A name stands for all
#: its parametrisations ("*": the whole module); ``make test`` runs them all.
SLOW: dict[str, set[str]] = {
    "test_agent.py": {
        "test_learns_pendulum_across_seeds",
        "test_losses_are_the_papers_equations_on_constant_networks",
        "test_squashed_log_prob_matches_change_of_variables",
    },
    "test_archive.py": {
        "test_a_saved_study_restores_into_a_fresh_folder_where_nothing_is_trained_again",
    },
    "test_baseline.py": {
        "test_cli_reference_policies",
        "test_cli_save_load_report_and_no_overwrite",
        "test_cli_search_bad_input_is_one_line",
        "test_cli_search_reports_its_cost_and_resumes",
        "test_interrupted_study_resumes_without_rerunning",
        "test_optuna_samplers_are_seeded",
        "test_parallel_workers_share_the_study",
        "test_robust_search_runs_each_trial_in_its_own_drawn_condition",
        "test_search_is_seeded_and_ranks_candidates",
    },
    "test_bench.py": {
        "test_bench_runs",
    },
    "test_cli.py": {
        "test_a_truncated_checkpoint_is_named_in_one_short_line_with_detail_under_v",
        "test_bad_input_exits_2_with_one_line_and_leaves_runs_untouched",
        "test_binary_files_are_one_line_errors_naming_the_file",
        "test_console_script_output_into_a_closed_pipe_is_quiet",
        "test_console_script_usage_errors_are_one_line",
        "test_console_script_with_stdout_closed",
        "test_cross_validate_in_parallel_gives_the_serial_tables",
        "test_cross_validate_out_must_name_a_file_and_replaces_only_its_own_tables",
        "test_png_out_is_replaced_only_with_force",
        "test_resume_through_the_cli_raises_the_budget",
        "test_train_test_cross_validate",
        "test_unknown_config_keys_get_a_did_you_mean",
        "test_unusable_files_and_folders_are_one_line_errors",
    },
    "test_conditions.py": {
        "test_a_randomised_run_records_its_draws_and_a_resume_continues_them",
        "test_bad_conditions_in_train_are_one_line_and_write_nothing",
        "test_randomize_off_trains_as_before",
    },
    "test_config.py": {
        "test_bad_input_is_one_line_naming_the_key",
        "test_group_files_state_only_what_differs_from_the_defaults",
        "test_yaml_round_trip",
    },
    "test_env.py": {
        "test_absurd_gains_fail_with_a_reason",
        "test_same_seed_same_trajectory_other_seed_differs",
        "test_sensible_gains_complete_a_lap_of_path1_from_the_camera",
        "test_stable_baselines3_sac_runs_on_the_env",
    },
    "test_faults.py": {
        "test_a_disk_fault_outside_train_is_one_line_and_exit_1",
        "test_a_failed_checkpoint_write_is_one_line_and_keeps_the_last_good_one",
        "test_a_full_disk_is_one_line_and_a_resume_on_a_larger_one_is_exact",
        "test_a_killed_worker_costs_only_its_own_trial",
        "test_a_signal_stops_train_with_a_checkpoint_and_resume_is_exact",
        "test_a_stop_at_an_evaluation_episode_postpones_it_to_the_resume",
        "test_resume_removes_the_temporary_files_a_kill_left",
        "test_second_sweep_launcher_on_one_sweep_folder_is_refused",
        "test_second_train_on_a_run_folder_is_refused_and_a_stale_lock_taken_over",
    },
    "test_gain_laps.py": {
        "test_cli_writes_the_figure_and_traces_and_replaces_them_only_with_force",
        "test_laps_record_the_gains_each_step_applied",
    },
    "test_hints.py": {
        "test_a_config_key_given_as_an_option_suggests_the_override",
    },
    "test_layout.py": {
        "test_a_late_import_that_closes_a_cycle_is_found",
    },
    "test_make.py": {
        "*",
    },
    "test_metrics.py": {
        "test_mean_ci_covers_true_mean_about_95_percent",
    },
    "test_obs_commands.py": {
        "test_a_run_with_the_option_trains_tests_and_checks_its_range",
    },
    "test_obs_prev_reward.py": {
        "test_a_run_with_the_option_trains_and_tests",
    },
    "test_perception.py": {
        "test_arc_curvature_within_10_percent",
        "test_show_path_frame_is_perceive_input_and_other_sizes_are_refused",
        "test_straight_line_e_m",
    },
    "test_perception_sim.py": {
        "test_points_and_curvature_on_real_floors_with_the_mecanum_camera",
        "test_points_and_curvature_on_rendered_frames",
    },
    "test_plant.py": {
        "test_bad_plant_values_are_one_line_errors",
        "test_cli_bad_plant_value_is_exit_2_with_one_line",
        "test_p3at_ideal_is_the_world_of_the_shipped_models",
        "test_shipped_model2_reproduces_its_recorded_trial",
    },
    "test_plots.py": {
        "test_cli_plot_writes_figures",
        "test_comparison_warns_about_different_training_paths",
        "test_each_metrics_file_is_read_once",
        "test_figure_defects_a_reader_met",
        "test_figures_say_what_their_curves_are",
        "test_plot_comparison_into_out_dir",
        "test_plot_says_where_it_wrote",
        "test_plot_single_run_writes_png_and_pdf",
        "test_plot_sweep_folder",
        "test_replotting_the_same_run_rewrites_identical_files",
        "test_sweep_figures_claim_a_ci_only_with_seeds_to_have_one",
    },
    "test_pool.py": {
        "test_a_job_whose_workers_keep_dying_comes_back_as_died_and_the_others_finish",
        "test_a_killed_worker_costs_only_its_job_which_is_started_again",
        "test_a_test_whose_worker_died_is_one_error_once_the_others_finished",
        "test_test_jobs_run_each_in_its_own_process_and_a_killed_one_is_retried",
    },
    "test_progress.py": {
        "test_a_warm_up_only_run_says_it_never_trained",
        "test_train_resume_and_test_print_progress_to_a_log",
    },
    "test_ray.py": {
        "*",
    },
    "test_real_tables.py": {
        "test_cli_bad_input_is_one_line_and_exit_2",
    },
    "test_renderers.py": {
        "test_warp_agrees_with_tiny_renderer_along_the_paths",
        "test_warp_agrees_with_tiny_renderer_on_a_real_floor",
    },
    "test_report.py": {
        "test_report_compares_our_agent_with_sb3_on_the_same_lambda_path_and_budget",
        "test_report_marks_runs_trained_with_other_code_and_names_copies",
        "test_report_refuses_an_existing_out_and_unknown_inputs_writing_nothing",
        "test_report_tables_statistics_figures_and_compute",
        "test_summary_sentences_state_each_verdict_with_its_numbers",
        "test_the_smooth_gains_contender_is_the_sweep_of_highest_final_success_then_lowest_e_m",
    },
    "test_robustness.py": {
        "test_a_killed_worker_costs_only_its_own_test_which_is_started_again",
        "test_bad_input_is_one_line_and_writes_nothing",
        "test_make_robustness_writes_every_table_and_the_heat_map_and_a_rerun_reads_tests_back",
    },
    "test_runner.py": {
        "test_model_labels_tell_runs_on_one_path_apart",
        "test_resume_after_budget_equals_uninterrupted_run",
        "test_resume_after_kill_9_equals_uninterrupted_run",
        "test_resume_refuses_a_budget_below_what_was_trained",
        "test_resume_refuses_a_metrics_csv_it_did_not_write",
        "test_resume_refuses_a_metrics_or_eval_csv_with_a_row_missing_or_renumbered",
        "test_resume_refuses_an_empty_or_non_mapping_config",
        "test_resume_rejects_a_corrupt_or_foreign_latest_checkpoint",
        "test_shipped_model_reproduces_its_recorded_trials",
        "test_shipped_models_load_and_are_cached",
        "test_test_run_is_deterministic_and_cached",
        "test_test_run_reuses_a_test_only_on_the_same_path_file",
        "test_train_and_test_use_the_runs_torch_threads",
        "test_train_writes_every_file_with_expected_columns",
    },
    "test_sb3_sac.py": {
        "test_existing_folders_are_refused",
        "test_resume_continues_as_the_uninterrupted_run",
        "test_resuming_a_finished_run_rewrites_none_of_its_files",
        "test_run_folder_has_the_projects_format",
        "test_sigterm_stops_at_an_episode_end_with_a_checkpoint_and_the_cli_resumes",
    },
    "test_search_gains.py": {
        "test_a_budget_from_the_learners_is_the_median_of_their_lambda_1_env_steps",
        "test_an_interrupted_search_resumes_its_study",
        "test_baseline_runs_each_path_as_a_job_with_the_same_table",
        "test_searches_and_tests_every_sampler_and_seed_and_a_rerun_searches_nothing",
    },
    "test_seed_stats.py": {
        "test_identical_groups_show_no_difference",
        "test_improvement_reads_better_for_higher_success_and_for_lower_convergence_episodes",
    },
    "test_sim.py": {
        "test_pure_pursuit_completes_a_lap",
        "test_show_path_cli",
    },
    "test_smoothness.py": {
        "test_bad_caps_and_residual_input_is_one_line_exit_2",
        "test_run_folder_written_before_the_smoothness_columns_resumes_and_reads",
    },
    "test_sweep.py": {
        "test_a_sweep_folder_holds_one_grid",
        "test_bad_sweep_input_fails_before_any_trial",
        "test_failed_ray_connection_writes_nothing",
        "test_failing_trial_is_recorded_and_the_others_go_on",
        "test_local_workers_die_with_a_killed_driver",
        "test_sb3_trials_are_train_sb3_runs_and_continue_an_earlier_train_sb3_folder",
        "test_sweep_2x2_completes_rerun_skips_and_plots",
    },
    "test_testcache.py": {
        "test_a_dotted_override_changes_the_runs_own_node_and_a_group_replaces_it",
        "test_cli_test_and_cross_validate_take_overrides",
        "test_overrides_are_part_of_the_tests_identity",
        "test_testing_and_plotting_a_shipped_model_leaves_git_status_clean",
    },
}


#: The longest test files (minutes of the suite's ~14 CPU-minutes): collected first, so that
#: with ``-n 2`` (``make test``) one worker starts them while the other runs the rest.
FIRST = ("test_make.py",)


def pytest_collection_modifyitems(config, items) -> None:
    for item in items:
        names = SLOW.get(item.path.name, set())
        if "*" in names or item.originalname in names:
            item.add_marker(pytest.mark.slow)
    items.sort(key=lambda item: item.path.name not in FIRST)  # stable: the rest keep their order


# ---------------------------------------------------------------- --strict-skips

#: Skips that ``--strict-skips`` (``make test``) allows, by test (file::name) and why: each
#: depends on the platform, not on this project's set-up. Any other skip fails the session.
ALLOWED_SKIPS: dict[str, str] = {
    "test_sweep.py::test_local_workers_die_with_a_killed_driver": "pidfds (the stop-with-driver watch) exist on Linux only",
}


def pytest_addoption(parser) -> None:
    parser.addoption("--strict-skips", action="store_true",
                     help="fail the session if a test skips that conftest.ALLOWED_SKIPS does not list")


_skipped: list[tuple[str, str]] = []


def pytest_runtest_logreport(report) -> None:
    if report.skipped and not hasattr(report, "wasxfail"):
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
        _skipped.append((report.nodeid, reason))


def _disallowed_skips() -> list[tuple[str, str]]:
    def key(nodeid: str) -> str:
        file, _, name = nodeid.partition("::")
        return f"{Path(file).name}::{name.split('[')[0]}"
    return [(nodeid, reason) for nodeid, reason in _skipped if key(nodeid) not in ALLOWED_SKIPS]


def pytest_sessionfinish(session, exitstatus) -> None:
    if session.config.getoption("--strict-skips") and _disallowed_skips() and exitstatus == 0:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:
    if config.getoption("--strict-skips"):
        bad = _disallowed_skips()
        terminalreporter.section("strict skips")
        terminalreporter.write_line(f"{len(bad)} skip(s) not in conftest.ALLOWED_SKIPS" + (":" if bad else ""))
        for nodeid, reason in bad:
            terminalreporter.write_line(f"  {nodeid}: {reason}")


# ---------------------------------------------------------------- fixtures


@pytest.fixture(scope="session")
def short_path() -> Path:
    """``tests/fixtures/short_path.yaml``: a short closed path, so that an episode takes seconds."""
    return Path(__file__).parent / "fixtures" / "short_path.yaml"


@pytest.fixture(scope="session")
def tiny(short_path) -> list[str]:
    """Overrides of a tiny training run on the short path: 16-wide networks, 16-transition
    batches, updates after 30 steps, episodes of at most 30 steps, a 1-trial evaluation every
    2 episodes. A test adds its budget (and may override any of these: the last one wins)."""
    return [f"path={short_path}", "algo.hidden=16", "algo.batch_size=16", "algo.warmup_steps=30",
            "env.max_steps=30", "run.eval_every=2", "run.eval_episodes=1"]


# A child's own code pauses it: after it has written row N of a metrics.csv it sends itself
# SIGSTOP, so the test acts on a process frozen at a known row (no race with a fast episode).
_PAUSE_HOOK = """\
import os, signal
signal.signal(signal.SIGINT, signal.SIG_DFL)
from lsacpid.storage import fileio
_write = fileio.CsvAppender.write
def _pausing_write(self, row):
    _write(self, row)
    if self.path.name == "metrics.csv":
        with open(self.path, newline="") as f:
            if sum(1 for _ in f) - 1 == {rows}:
                os.kill(os.getpid(), signal.SIGSTOP)
fileio.CsvAppender.write = _pausing_write
"""


def start_paused(main: str, rows: int, args: Sequence[str] = (), **popen) -> subprocess.Popen:
    """``python -c MAIN ARGS`` in a child process that stops itself (SIGSTOP) right after it has
    written row ``rows`` of a ``metrics.csv``; returns once it has, the child frozen there.
    SIGINT has its default disposition in the child (a suite started in the background by a
    non-interactive shell has it ignored, and train leaves an ignored SIGINT ignored)."""
    proc = subprocess.Popen([sys.executable, "-c", _PAUSE_HOOK.format(rows=rows) + main, *args], **popen)
    deadline = time.monotonic() + PATIENCE_S
    while True:
        pid, status = os.waitpid(proc.pid, os.WUNTRACED | os.WNOHANG)
        if pid and os.WIFSTOPPED(status):
            return proc
        if pid:  # it ended: let Popen see the exit status
            proc.returncode = os.waitstatus_to_exitcode(status)
            err = proc.stderr.read() if proc.stderr else ""
            pytest.fail(f"the child ended (exit {proc.returncode}) before row {rows} of metrics.csv: {err}")
        if time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"the child wrote no row {rows} of metrics.csv within {PATIENCE_S} s")
        time.sleep(0.02)


#: ``python -c`` code of the console script, for :func:`start_paused`.
CLI_MAIN = "from lsacpid.cli import run; run()"


# The shipped models' recorded trials (models/*/test_*.csv) were written on the development
# machine's AVX-512 CPU. On another instruction set the same code rounds differently in the
# last bits (numpy's and torch's kernels dispatch on it), and the closed loop amplifies that:
# on 2026-12-18's AVX2 AMD EPYC, models/ideal/model2's first four path-2 trials took 803-807
# steps against the recorded 804-806, and one of models/model2's (sensor noise, loop delay)
# lapped where the record lost the line. So a rerun is the record to the last digit only on
# the CPU kind that wrote it. The rows the record-checking tests rerun are recorded per CPU kind
# in tests/fixtures/records/<kind>/ (same relative path as the shipped file, e.g.
# tests/fixtures/records/AVX2/models/model2/test_path2.csv), written by `lsacpid test COPY
# --path P --episodes N` of a copy of the model folder on a CPU of that kind.
RECORDS_CPU_CAPABILITY = "AVX512"
RECORDS_DIR = Path(__file__).parent / "fixtures" / "records"


def _csv_rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="session")
def assert_reruns_records() -> Callable[[Sequence[dict], Path, Sequence[str]], None]:
    """``check(rerun, shipped_csv, keys)``: trial rows (csv.DictReader dicts) rerun against the
    first ``len(rerun)`` rows of a shipped record (a path below the repository root). On the CPU
    kind that wrote the shipped record, or one with its own record under RECORDS_DIR, the rows'
    ``keys`` equal that record's to the last digit. On any other kind every trial has the shipped
    record's seed and outcome (success, fail reason), its steps within 1 % and its mean |e_m|
    within 10 % (rounding's drift)."""
    def check(rerun: Sequence[dict], shipped_csv: Path, keys: Sequence[str]) -> None:
        shipped_csv = Path(shipped_csv).resolve()
        kind = torch.backends.cpu.get_cpu_capability()
        own = RECORDS_DIR / kind / shipped_csv.relative_to(ROOT)
        exact = shipped_csv if kind == RECORDS_CPU_CAPABILITY else own if own.is_file() else None
        recorded = _csv_rows(exact or shipped_csv)[:len(rerun)]
        assert len(rerun) == len(recorded) > 0
        if exact is not None:
            assert [{k: r[k] for k in keys} for r in rerun] == [{k: r[k] for k in keys} for r in recorded], exact
            return
        outcome = ("trial", "seed", "success", "fail_reason")
        assert [[r[k] for k in outcome] for r in rerun] == [[r[k] for k in outcome] for r in recorded]
        for new, old in zip(rerun, recorded):
            assert abs(int(new["steps"]) - int(old["steps"])) <= 0.01 * int(old["steps"]), new["trial"]
            assert float(new["mean_abs_em"]) == pytest.approx(float(old["mean_abs_em"]), rel=0.1), new["trial"]
    return check


def _processes() -> dict[int, tuple[int, bytes]]:
    """Every process on this machine: pid -> (parent pid, command line), from Linux ``/proc``."""
    found = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            parent = int(stat.read_text().rsplit(")", 1)[1].split()[1])
            found[int(stat.parent.name)] = (parent, (stat.parent / "cmdline").read_bytes())
        except (OSError, ValueError, IndexError):
            continue
    return found


def job_processes(driver: int) -> list[int]:
    """The job processes of ``driver`` (``lsacpid.experiments.pool``): the children of its fork
    server, or its spawned children; not the server itself nor multiprocessing's resource tracker."""
    procs = _processes()
    servers = {pid for pid, (parent, cmd) in procs.items() if parent == driver and b"forkserver" in cmd}
    return sorted(pid for pid, (parent, cmd) in procs.items()
                  if parent in servers or (parent == driver and b"spawn_main" in cmd))
