"""Shared fixtures: paths of the shipped scenarios in ``scenarios/``; Ctrl-C, hang-up and
SIGTERM given back to the tests when the runner ignores them (:func:`pytest_configure`); a
hung test ends as a failure that says where it hung (:func:`pytest_timeout_set_timer`)."""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from pathlib import Path

import pytest

CHILD_GRACE_S = 60.0
"""A test that still runs ``CHILD_GRACE_S`` before its pytest-timeout (``timeout`` in
``pyproject.toml``: 600 s) first stops every process below this one with SIGABRT, which makes
a Python child print its stack (``PYTHONFAULTHANDLER``) where the test shows what it said; at
the timeout the test fails with this process's stacks and the run goes on. The slowest test
takes 32 s quiet (``pytest --durations=30``, 2026-12-24); one CI run hung at 99 % until its
5400 s ran out (stop 31)."""


def pytest_configure(config) -> None:
    """A runner that starts the tests with SIGINT ignored (a background job of a
    non-interactive shell, ``nohup``) hands that on to every process the tests start, and the
    command line keeps an ignored signal ignored, as it should (``docs/limits.md``). Then no
    Ctrl-C the signal tests send arrives at all (7 of them failed so). The tests are about a
    Ctrl-C that reaches the command, so this process takes SIGINT back (its children start with
    the default action; pytest-xdist starts its workers after this)."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    # the same for a hang-up: under ``nohup`` SIGHUP is ignored and every command the tests
    # start kept it ignored, so 5 SIGHUP tests saw a run finish instead (clean-clone CI under
    # nohup, stop 31); SIGTERM likewise, should a runner ignore it
    for name in ("SIGHUP", "SIGTERM"):
        sig = getattr(signal, name, None)
        if sig is not None and signal.getsignal(sig) is signal.SIG_IGN:
            signal.signal(sig, signal.SIG_DFL)
    # every Python the tests start prints its stack on SIGABRT (the watchdog below)
    os.environ.setdefault("PYTHONFAULTHANDLER", "1")


def _abort_descendants(nodeid: str) -> None:
    """SIGABRT every process below this one, and say so on this process's standard error."""
    import psutil  # noqa: PLC0415 - dask's dependency; needed only once a test hangs

    try:
        kids = psutil.Process().children(recursive=True)
    except psutil.Error:
        return
    for kid in kids:
        try:
            what = " ".join(kid.cmdline())[:300]
            kid.send_signal(signal.SIGABRT)
        except psutil.Error:
            continue
        print(f"conftest: {nodeid} was still running {CHILD_GRACE_S:.0f} s before its "
              f"timeout: SIGABRT to pid {kid.pid}: {what}", file=sys.__stderr__, flush=True)


@pytest.hookimpl(tryfirst=True, optionalhook=True)
def pytest_timeout_set_timer(item, settings):
    """pytest-timeout's signal timer in two steps: ``CHILD_GRACE_S`` before the timeout the
    test's hung processes are stopped with their stacks (:func:`_abort_descendants`), then at
    the timeout pytest-timeout fails the test as it would. Other methods: pytest-timeout's."""
    if (settings.method != "signal" or settings.timeout <= CHILD_GRACE_S
            or threading.current_thread() is not threading.main_thread()):
        return None
    import pytest_timeout  # noqa: PLC0415

    def last(signum, frame):
        __tracebackhide__ = True
        pytest_timeout.timeout_sigalrm(item, settings)

    def first(signum, frame):
        _abort_descendants(item.nodeid)
        signal.signal(signal.SIGALRM, last)
        signal.setitimer(signal.ITIMER_REAL, CHILD_GRACE_S)

    def cancel():
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, signal.SIG_DFL)

    item.cancel_timeout = cancel
    signal.signal(signal.SIGALRM, first)
    signal.setitimer(signal.ITIMER_REAL, settings.timeout - CHILD_GRACE_S)
    return True


def said(proc, timeout: float = 30.0):
    """``(stdout, stderr)`` of a test's ``subprocess.Popen`` for a failure message, without
    waiting forever: a process still running is killed first, with everything it started, and
    the pipes are read for at most ``timeout`` s (a process it started in a session of its
    own, such as a dask worker, may hold them open after it ended)."""
    import subprocess  # noqa: PLC0415

    import psutil  # noqa: PLC0415

    if proc.poll() is None:
        try:
            kids = psutil.Process(proc.pid).children(recursive=True)
        except psutil.Error:
            kids = []
        for kid in kids:
            with contextlib.suppress(psutil.Error):
                kid.kill()
        with contextlib.suppress(OSError):
            proc.kill()
    try:
        return proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        for pipe in (proc.stdout, proc.stderr):
            with contextlib.suppress(OSError, AttributeError):
                pipe.close()
        return (f"(its output pipes were still held open {timeout:g} s after it ended)", "")


def read_to_eof(pipe, timeout: float) -> bytes:
    """Read a binary pipe to its end, failing the test if that takes longer than ``timeout``
    s (``pipe.read()`` waits forever when some process keeps the write end open)."""
    import select  # noqa: PLC0415
    import time  # noqa: PLC0415

    fd, chunks = pipe.fileno(), []
    end = time.monotonic() + timeout
    while True:
        left = end - time.monotonic()
        if left <= 0 or not select.select([fd], [], [], left)[0]:
            pytest.fail(f"the pipe did not reach its end within {timeout:g} s")
        chunk = os.read(fd, 65536)
        if not chunk:
            return b"".join(chunks)
        chunks.append(chunk)


SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"
SHIPPED = tuple(sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml")))


def shipped_path(name: str) -> Path:
    """Path of the shipped scenario ``scenarios/<name>.yaml`` (fails the test if missing)."""
    path = SCENARIO_DIR / f"{name}.yaml"
    if not path.is_file():
        pytest.fail(f"no shipped scenario {name!r} (have: {', '.join(SHIPPED)})")
    return path


@pytest.fixture
def scenario_path():
    """``scenario_path("paper_fig9")`` -> Path of ``scenarios/paper_fig9.yaml``."""
    return shipped_path


@pytest.fixture(params=SHIPPED)
def shipped_scenario_path(request) -> Path:
    """Every shipped scenario, one test per file."""
    return shipped_path(request.param)


@pytest.fixture
def block_frictionless_path() -> Path:
    return shipped_path("block_frictionless")


@pytest.fixture
def block_friction_path() -> Path:
    return shipped_path("block_friction")


@pytest.fixture
def paper_fig9_path() -> Path:
    return shipped_path("paper_fig9")


@pytest.fixture
def paper_fig11_path() -> Path:
    return shipped_path("paper_fig11")


@pytest.fixture
def experiment_path() -> Path:
    return shipped_path("experiment")


@pytest.fixture
def corridor_path() -> Path:
    return shipped_path("corridor")


@pytest.fixture
def warehouse_path() -> Path:
    return shipped_path("warehouse")


@pytest.fixture
def blocked_goal_path() -> Path:
    return shipped_path("blocked_goal")


@pytest.fixture(autouse=True, scope="session")
def _private_cache(tmp_path_factory):
    """Keep the on-disk caches (wrench cones, control sets) of the tests out of ~/.cache."""
    import os

    old = os.environ.get("STABLE_TRANSPORT_CACHE")
    os.environ["STABLE_TRANSPORT_CACHE"] = str(tmp_path_factory.mktemp("cache"))
    yield
    if old is None:
        os.environ.pop("STABLE_TRANSPORT_CACHE", None)
    else:
        os.environ["STABLE_TRANSPORT_CACHE"] = old


# --- the quick tier: pytest -m "not slow" ---------------------------------------------------

SLOW_MODULES = frozenset({
    "test_benchmark.py", "test_cone_worker.py", "test_plan_animate.py", "test_planners.py",
    "test_planning_bounds.py", "test_planning_kernels.py", "test_planning_v2.py",
    "test_signals.py", "test_simulation.py", "test_simulation_dart.py", "test_sweep.py",
    "test_sweep_cluster.py", "test_planning_v3.py", "test_planning_lead.py",
    "test_simulation_executed.py",
    "test_simulation_perturb.py", "test_sweep_failures.py", "test_sweep_security.py",
    "test_first_run.py", "test_attack_memory.py", "test_attack_files.py",
    "test_support_intervals.py", "test_exactness_motions.py", "test_issue21_exact_input.py",
    "test_cache_forged.py", "test_engine_gather.py", "test_route_bound.py",
})
"""Modules that plan, simulate, run sweeps on Dask, signal or limit whole command runs, or
search exact cones over many random inputs: all slow."""

SLOW_TESTS = frozenset("""
test_animation.py::test_path_gif_frames_size_and_bytes
test_animation.py::test_sim_gif_frames_and_bytes
test_api.py::test_plan_takes_a_scenario_or_its_file_and_matches_the_planner
test_api.py::test_the_readme_notebook_example_runs_as_it_is
test_cache_integrity.py::test_damaged_bytes_never_change_a_label
test_cache_integrity.py::test_three_of_86_facets_from_a_partial_write
test_cache_integrity.py::test_two_processes_writing_the_same_entry
test_classify.py::test_facets_match_lp_four_parts_cheap_twists
test_classify.py::test_facets_match_lp_one_part
test_classify.py::test_facets_match_lp_three_parts
test_classify.py::test_facets_match_lp_two_parts
test_classify.py::test_fallback_on_a_big_cone
test_classify.py::test_fallback_when_cdd_fails
test_classify.py::test_fallback_when_facets_are_missing
test_classify.py::test_margin_invariant_under_rigid_motion
test_classify.py::test_margin_is_scale_free
test_classify.py::test_margin_means_distance_to_the_cone
test_classify.py::test_random_frictionless_assemblies
test_cli.py::test_map_writes_csv_and_figures
test_cone_exactness.py::test_facets_agree_with_the_float_double_description
test_cone_exactness.py::test_facets_equal_the_brute_force_exact_ones
test_cone_exactness.py::test_issue_yaml_through_the_cli
test_cone_exactness.py::test_margins_are_positive_only_inside_the_exact_cone
test_cone_exactness.py::test_near_degenerate_fences_never_give_an_inexact_p
test_cone_exactness.py::test_verification_accepts_and_rejects
test_exactness_frames.py::test_scaling_by_1e_minus_3_to_1e5_changes_no_label
test_exactness_frames.py::test_translation_by_1e7_sizes_changes_no_label
test_exactness_labels.py::test_near_degenerate_contacts_that_raised_solver_errors
test_exactness_oracle.py::test_near_degenerate_facets_method_never_contradicts_the_exact_problem
test_exactness_oracle.py::test_near_degenerate_lp_method_never_contradicts_the_exact_problem
test_exactness_oracle.py::test_shipped_scenario_labels_are_exact
test_export.py::test_ros2_bag_round_trip
test_figure_process.py::test_bad_input_is_one_line_even_when_matplotlib_has_something_to_say
test_figure_process.py::test_map_figures_are_byte_identical_drawn_in_parallel_or_in_process
test_figure_process.py::test_no_fork_or_no_pickle_means_figures_drawn_in_process
test_figure_process.py::test_sigterm_while_drawing_leaves_no_process_of_the_run
test_figure_process.py::test_uniqueness_stays_the_function_after_its_submodule_is_imported
test_fuzz_api.py::test_json_is_always_strict
test_fuzz_cli.py::test_classify_with_random_arguments
test_fuzz_cli.py::test_negative_numbers_in_any_notation
test_fuzz_cli.py::test_plan_with_random_time_limits_and_seeds
test_fuzz_csv.py::test_byte_flips_are_refused_or_harmless
test_fuzz_csv.py::test_malformed_files_exit_2_with_one_line
test_fuzz_scenario.py::test_random_byte_edits
test_plotting.py::test_figures_are_byte_identical
test_perturb_layer.py::test_map_perturb_end_to_end_is_deterministic
test_perturb_layer.py::test_plan_perturb_reports_fractions_with_units_after_the_timed_part
test_perturb_layer.py::test_map_layer_rows_are_the_same_in_process_and_on_dask
test_properties.py::test_mirror_symmetry
test_properties.py::test_near_duplicate_contacts_random
test_properties.py::test_p_and_i_agree_with_brute_force_one_part
test_properties.py::test_p_and_i_agree_with_brute_force_two_parts
test_properties.py::test_p_twists_generate_random_support_mixtures
test_properties.py::test_rigid_change_of_assembly_frame
test_properties.py::test_scaling_lengths_with_cors_changes_nothing
test_properties.py::test_scaling_masses_changes_nothing
test_properties.py::test_translations_u_only_in_the_band_and_match_translation_set
test_reachability.py::test_the_ladder_in_two_parts_answers_as_the_whole
test_support_conservative.py::test_true_support_wrenches_inside_corner_hull
test_uniqueness.py::test_enumeration_agrees_with_brute_force
""".split())
"""Tests measured at 3.4 s or more (all parameters) in one run at load 14 on 2 cores (about
0.5 s quiet): ``pytest --durations=60``, 2026-12-23. A test marked ``@pytest.mark.slow`` in its
file is slow too."""


def pytest_collection_modifyitems(config, items):
    """Mark the slow tier (``SLOW_MODULES``, ``SLOW_TESTS``): ``pytest -m "not slow"`` is the
    quick tier for everyday work; plain ``pytest`` (README, CI) runs everything."""
    for item in items:
        path = Path(str(item.fspath))
        key = f"{path.name}::{getattr(item, 'originalname', None) or item.name}"
        if path.parent.name == "tests" and (path.name in SLOW_MODULES or key in SLOW_TESTS):
            item.add_marker(pytest.mark.slow)


def planning_floor(name: str = "open_floor"):
    """``(scenario, certified control set, bodies)`` of a shipped planning scenario (the control
    set from the run's cache, as ``plan`` builds it)."""
    from stable_transport.planners import plan as plan_mod  # noqa: PLC0415
    from stable_transport.planners.collision import assembly_bodies  # noqa: PLC0415
    from stable_transport.scenario import load_scenario  # noqa: PLC0415

    sc = load_scenario(shipped_path(name))
    spec = sc.planning
    cs = plan_mod.cached_control_set(sc.assembly, spec.speed_linear, spec.speed_angular,
                                     sc.content_hash, min_margin=spec.min_margin)
    return sc, cs, assembly_bodies(sc.assembly)


def floor_steering(sc, cs, bodies, dt: float = 0.05):
    """The planner's exact steering (numpy reference, no compiled kernel) on the workspace box
    alone (no obstacles), and its collision world: ``(Steering, World)``."""
    from stable_transport import control_set as csm  # noqa: PLC0415
    from stable_transport.planners import plan as plan_mod  # noqa: PLC0415
    from stable_transport.planners.collision import World  # noqa: PLC0415
    from stable_transport.planners.steering import Steering  # noqa: PLC0415

    spec = sc.planning
    world = World(spec.workspace, (), bodies,
                  plan_mod.CLEARANCE_FRACTION * plan_mod._size(bodies))
    turns, pushes = plan_mod._turns_and_pushes(cs)
    return Steering(turns, pushes, dt, world.motion_free, contains=cs.contains,
                    scale=lambda t: csm.scale_to_speed(t, spec.speed_linear,
                                                       spec.speed_angular)), world
