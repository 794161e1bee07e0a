"""MLflow tracking of the pipeline's stages.

The store is SQLite, ``mlflow.db`` at the repository root (``DVC_ROOT`` when DVC runs a queued
experiment in a temporary copy, else the git top level, else the working directory);
``MLFLOW_TRACKING_URI`` overrides it, e.g. for a shared tracking server. Runs go to the
experiment ``freemesh``:

* one **pipeline run** per pipeline (a ``dvc repro``, a ``dvc exp run``, a sweep job), found or
  made by the first stage that logs: tag ``kind = pipeline``, named by what differs (the sweep's
  overrides, the DVC experiment, else the profile and commit), holding every parameter of
  ``params.yaml`` and the evaluation's averages, so that the dashboard's compare view of
  pipeline runs reads as Tables 7 and 8. It starts when its first stage starts and ends when
  its latest stage ends (each stage moves the end on, and passes on its status);
* one **stage run** per stage, nested under its pipeline run (``mlflow.parentRunId``), with tags
  ``kind = stage``, ``stage``, ``commit`` and ``pipeline`` (the hash of ``params.yaml``, which
  identifies the pipeline: a stage re-run at a later commit joins the same pipeline run).
  Metrics use namespaced keys (``a2c/return``, ``extraction/samples``, ``fnn/loss``,
  ``evolve/total_elements``, ``eval/<domain>/<metric>``, ``eval/mean/<metric>`` ...).

``python -m freemesh.pipeline.tracking`` starts the dashboard (``mlflow ui``) on this store,
waits until it answers and prints the address of the runs table; stopping the command (Ctrl-C,
SIGTERM) stops the server and every process it started. A local store keeps its artifacts
(the report, mesh pictures) in ``mlruns/`` beside the database.

Tracking never costs a stage its outputs: any tracking failure (a locked database, a server
down) is reported once on standard error as a warning and tracking is switched off for the
rest of the stage. A stage stopped by SIGTERM (``kill``, ``dvc queue kill``, a scheduler) ends its
run as KILLED instead of leaving it RUNNING.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from freemesh.io.places import repo_root

EXPERIMENT = "freemesh"


def tracking_uri() -> str:
    return os.environ.get("MLFLOW_TRACKING_URI") or f"sqlite:///{repo_root() / 'mlflow.db'}"


def commit() -> str:
    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "nogit"


def flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out |= flatten(v, f"{key}.")
        else:
            out[key] = v
    return out


def ensure_store() -> None:
    """Create the database and the experiment once (before parallel jobs race to do it)."""
    with StageRun("setup", log_system=False):
        pass


def run_name() -> str:
    """What a pipeline run is called: what differs — a sweep job's overrides, else the profile
    with the DVC experiment's name or the commit."""
    exp = os.environ.get("DVC_EXP_NAME", "")
    if exp.startswith("sweep:"):
        return exp
    profile = "?"
    try:
        import yaml

        with open("params.yaml", encoding="utf-8") as f:
            profile = (yaml.safe_load(f) or {}).get("profile", "?")
    except (OSError, ValueError):
        pass
    return f"profile={profile} ({f'experiment {exp}' if exp else commit()})"


class StageRun:
    """One MLflow run for one stage; every method is safe to call when tracking is down."""

    def __init__(
        self,
        stage: str,
        params: Mapping[str, Any] | None = None,
        pipeline: str | None = None,
        log_system: bool = True,
    ) -> None:
        self.stage = stage
        self.params = params or {}
        self.pipeline = pipeline
        self.enabled = os.environ.get("FREEMESH_TRACKING", "1") != "0"
        self.run_id: str | None = None
        self.parent_id: str | None = None
        self._client = None
        self._t0 = time.time()
        self.log_system = log_system
        self._old_sigterm = None

    # -- plumbing

    def _fail(self, exc: BaseException) -> None:
        if self.enabled:
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            print(
                f"warning: MLflow tracking failed ({first}); the stage goes on untracked",
                file=sys.stderr,
            )
        self.enabled = False

    def __enter__(self) -> StageRun:
        if not self.enabled:
            return self
        try:
            os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
            # A server that is down should cost seconds, not minutes of retries.
            os.environ.setdefault("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "1")
            os.environ.setdefault("MLFLOW_HTTP_REQUEST_TIMEOUT", "5")
            import mlflow
            from mlflow.tracking import MlflowClient

            uri = tracking_uri()
            _precheck(uri)
            mlflow.set_tracking_uri(uri)
            self._client = MlflowClient()
            if self.stage == "setup":  # the store and the experiment only
                self.experiment_id()
                return self
            pipeline = self.pipeline or pipeline_tag()
            tags = {"kind": "stage", "stage": self.stage, "pipeline": pipeline}
            tags |= {"commit": commit(), "mlflow.runName": self.stage}
            if os.environ.get("DVC_EXP_NAME"):
                tags["dvc_experiment"] = os.environ["DVC_EXP_NAME"]
            self.parent_id = self._parent_run(pipeline)
            tags["mlflow.parentRunId"] = self.parent_id
            run = self._client.create_run(self.experiment_id(), self._start_ms(), tags=tags)
            self.run_id = run.info.run_id
            if threading.current_thread() is threading.main_thread():
                self._old_sigterm = signal.signal(signal.SIGTERM, _exit_on_sigterm)
            self.log_params(self.params)
        except Exception as exc:  # tracking must never stop a stage
            self._fail(exc)
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._old_sigterm is not None:
            signal.signal(signal.SIGTERM, self._old_sigterm)
            self._old_sigterm = None
        if not self.enabled or self.run_id is None:
            return
        try:
            if self.log_system:
                # MLflow keys allow no "@": evolve@r1 -> evolve_r1
                key = self.stage.replace("@", "_")
                self.log_metrics({f"{key}/seconds": time.time() - self._t0})
            killed = isinstance(exc, KeyboardInterrupt) or (
                isinstance(exc, SystemExit) and exc.code == 128 + signal.SIGTERM
            )
            status = "FINISHED" if exc_type is None else "KILLED" if killed else "FAILED"
            end = int(time.time() * 1000)
            self._client.set_terminated(self.run_id, status=status, end_time=end)
            if self.parent_id is not None:
                # The pipeline run spans its stages: it ends with the latest of them, in its
                # state (a failed stage leaves the pipeline failed until it is re-run).
                self._client.set_terminated(self.parent_id, status=status, end_time=end)
        except Exception as e:
            self._fail(e)

    def _start_ms(self) -> int:
        return int(self._t0 * 1000)

    def experiment_id(self) -> str:
        exp = self._client.get_experiment_by_name(EXPERIMENT)
        if exp is not None:
            return exp.experiment_id
        # The dashboard should open on training runs, not MLflow 3's GenAI overview; MLflow
        # 3.18's UI does not read this yet (README, "Tracking"), later versions may.
        tags = {"mlflow.experimentKind": "custom_model_development"}
        location = artifact_location(tracking_uri())
        return self._client.create_experiment(EXPERIMENT, location, tags=tags)

    def _parent_run(self, pipeline: str) -> str:
        """The pipeline run this stage belongs to, made (with all parameters) if it is new."""
        exp_id = self.experiment_id()
        found = self._client.search_runs(
            [exp_id], f"tags.kind = 'pipeline' and tags.pipeline = '{pipeline}'", max_results=1
        )
        if found:
            parent = found[0].info.run_id
            self._client.update_run(parent, status="RUNNING")
            return parent
        tags = {"kind": "pipeline", "pipeline": pipeline, "commit": commit()}
        tags["mlflow.runName"] = run_name()
        if os.environ.get("DVC_EXP_NAME"):
            tags["dvc_experiment"] = os.environ["DVC_EXP_NAME"]
        # It starts with its first stage (this one); each stage's end moves its end on.
        run = self._client.create_run(exp_id, self._start_ms(), tags=tags)
        parent = run.info.run_id
        try:
            import yaml

            with open("params.yaml", encoding="utf-8") as f:
                self._log_params(parent, yaml.safe_load(f) or {})
        except (OSError, ValueError):
            pass
        return parent

    # -- logging

    def set_tag(self, key: str, value: str) -> None:
        if self.enabled and self.run_id is not None:
            try:
                self._client.set_tag(self.run_id, key, value)
            except Exception as exc:
                self._fail(exc)

    def log_params(self, params: Mapping[str, Any]) -> None:
        if not (self.enabled and self.run_id is not None and params):
            return
        try:
            self._log_params(self.run_id, params)
        except Exception as exc:
            self._fail(exc)

    def _log_params(self, run_id: str, params: Mapping[str, Any]) -> None:
        from mlflow.entities import Param

        items = [Param(k, str(v)[:6000]) for k, v in flatten(params).items()]
        for s in range(0, len(items), 100):
            self._client.log_batch(run_id, params=items[s : s + 100])

    def log_to_pipeline(self, metrics: Mapping[str, float]) -> None:
        """Metrics on the pipeline run too (the figures its comparison is about)."""
        if self.enabled and self._client is not None and self.parent_id is not None:
            self._log_series(self.parent_id, {k: [(0, v)] for k, v in metrics.items()})

    def log_metrics(self, metrics: Mapping[str, float], step: int = 0) -> None:
        self.log_series({k: [(step, v)] for k, v in metrics.items()})

    def log_series(self, series: Mapping[str, Iterable[tuple[int, float]]]) -> None:
        """Many values per key in few calls: ``{key: [(step, value), ...]}``."""
        if self.enabled and self.run_id is not None:
            self._log_series(self.run_id, series)

    def _log_series(self, run_id: str, series: Mapping[str, Iterable[tuple[int, float]]]) -> None:
        try:
            from mlflow.entities import Metric

            now = int(time.time() * 1000)
            items = [
                Metric(k, float(v), now, int(step))
                for k, values in series.items()
                for step, v in values
                if v is not None
            ]
            for s in range(0, len(items), 1000):
                self._client.log_batch(run_id, metrics=items[s : s + 1000])
        except Exception as exc:
            self._fail(exc)

    def log_artifact(self, path: str | Path, folder: str | None = None) -> None:
        if self.enabled and self.run_id is not None and Path(path).exists():
            try:
                self._client.log_artifact(self.run_id, str(path), folder)
            except Exception as exc:
                self._fail(exc)


def _exit_on_sigterm(signum, frame) -> None:
    # Unwinds the stage like Ctrl-C would, so that __exit__ can close the run.
    raise SystemExit(128 + signum)


def artifact_location(uri: str) -> str | None:
    """Where a local SQLite store's runs keep their artifacts: ``mlruns/`` beside the database.

    MLflow's default is ``./mlruns`` of the directory the experiment was created in, which for
    ``dvc exp run --temp`` or a queued experiment is a temporary copy DVC deletes afterwards.
    A tracking server (any other URI) decides for itself: None."""
    if uri.startswith("sqlite:///"):
        return (Path(uri[len("sqlite:///") :]).parent / "mlruns" / EXPERIMENT).as_posix()
    return None


def _precheck(uri: str) -> None:
    """Fail fast on a SQLite store that cannot work (MLflow would retry for minutes)."""
    if uri.startswith("sqlite:///"):
        path = Path(uri[len("sqlite:///") :])
        if path.is_dir() or not path.parent.is_dir():
            raise OSError(f"cannot open the MLflow database {path}")


def pipeline_tag(params_path: str | Path = "params.yaml") -> str:
    """What identifies a pipeline: its parameters (the hash of ``params.yaml``), so that a stage
    re-run later — at another commit, when only its own code changed — joins the same
    pipeline run; each stage run records its own ``commit``."""
    from freemesh.pipeline.config import params_hash

    try:
        return f"params-{params_hash(params_path)}"
    except OSError:
        return "params-none"


def dashboard_url(port: int = 5000) -> str:
    """The dashboard's table of training runs (MLflow 3.18 opens its GenAI overview at the
    experiment's plain address; ``workflowType=machine_learning`` selects the runs)."""
    with StageRun("setup", log_system=False) as run:
        exp_id = run.experiment_id() if run.enabled else "1"
    return f"http://127.0.0.1:{port}/#/experiments/{exp_id}/runs?workflowType=machine_learning"


#: Seconds the dashboard may take to answer (MLflow 3.18's server, one worker, took 12 s on two
#: busy cores; with its default four workers and job runners, 50).
START_TIMEOUT = 180.0
#: Seconds the server's processes get to end after SIGTERM before they are killed.
STOP_GRACE = 10.0


class _Stopped(BaseException):
    """SIGINT, SIGTERM or SIGHUP while the dashboard runs: unwinds to stop the server."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def server_command(uri: str, port: int) -> list[str]:
    """``mlflow ui`` on the store, with one worker: one person reads the dashboard, and each
    worker is a process that imports MLflow before the port answers."""
    return [
        *(sys.executable, "-m", "mlflow", "ui", "--backend-store-uri", uri),
        *("--host", "127.0.0.1", "--port", str(port), "--workers", "1"),
    ]


def port_free(port: int) -> bool:
    """Whether the dashboard could listen on ``port`` (127.0.0.1): else a server answering
    there would pass for ours."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        try:
            sock.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def answers(url: str, timeout: float = 2.0) -> bool:
    """Whether an HTTP server answers at ``url`` (any status: an error page is an answer)."""
    import urllib.error
    import urllib.request

    try:
        with urllib.request.urlopen(url, timeout=timeout):
            return True
    except urllib.error.HTTPError:
        return True
    except (OSError, ValueError):  # refused, reset, timed out
        return False


def group_alive(pgid: int) -> bool:
    """Whether a process of group ``pgid`` still runs. Zombies do not count: a container's
    init may never reap the server's orphaned children, and they hold nothing."""
    proc = Path("/proc")
    if not proc.is_dir():  # not Linux: whether the group can still be signalled
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        return True
    for stat in proc.glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue  # ended while we looked
        if int(fields[2]) == pgid and fields[0] != "Z":
            return True
    return False


def stop_group(proc: subprocess.Popen, grace: float = STOP_GRACE) -> None:
    """End the server and every process it started (its own process group): SIGTERM, then
    SIGKILL for what is left after ``grace`` seconds."""
    pgid = proc.pid
    try:
        os.killpg(pgid, signal.SIGTERM)
    except ProcessLookupError:
        pass
    deadline = time.monotonic() + grace
    while time.monotonic() < deadline:
        proc.poll()  # reap the leader, so that it does not count as running
        if not group_alive(pgid):
            break
        time.sleep(0.1)
    else:
        try:
            os.killpg(pgid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    try:
        proc.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        pass


def _last_line(path: Path) -> str:
    """The last non-blank line of the server's log: usually why it stopped."""
    try:
        lines = [ln.strip() for ln in path.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    return lines[-1] if lines else ""


def serve(port: int = 5000, timeout: float = START_TIMEOUT) -> int:
    """Run the dashboard until it ends or the command is stopped; the exit status.

    The address is printed once the server answers HTTP, not when it is launched (MLflow's
    server takes from seconds to a minute to import). The server runs in a process group of
    its own, so that SIGINT, SIGTERM or SIGHUP here end all of it — ``mlflow ui`` starts
    uvicorn and job runners, which would otherwise keep serving the port."""
    import tempfile

    uri = tracking_uri()
    print(f"MLflow store: {uri}", flush=True)
    if not port_free(port):
        print(f"error: port {port} is in use (a dashboard running? --port N)", file=sys.stderr)
        return 1
    url = dashboard_url(port)  # creates the store and the experiment first
    log = Path(tempfile.gettempdir()) / f"freemesh-dashboard-{port}.log"
    print(f"starting mlflow ui on port {port} (its log: {log}) ...", flush=True)

    def stop(signum: int, frame: object) -> None:
        raise _Stopped(signum)

    caught = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    before = {s: signal.signal(s, stop) for s in caught}
    env = dict(os.environ)
    # Job execution (MLflow's GenAI jobs) starts eight more processes; the runs table needs none.
    env.setdefault("MLFLOW_SERVER_ENABLE_JOB_EXECUTION", "false")
    env.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
    proc = None
    try:
        with log.open("w") as out:
            proc = subprocess.Popen(
                server_command(uri, port),
                stdin=subprocess.DEVNULL,
                stdout=out,
                stderr=subprocess.STDOUT,
                env=env,
                start_new_session=True,
            )
        deadline = time.monotonic() + timeout
        while not answers(f"http://127.0.0.1:{port}/"):
            if proc.poll() is not None:
                why = _last_line(log)
                print(
                    f"error: mlflow ui ended (status {proc.returncode}) before it answered on "
                    f"port {port}{': ' + why if why else ''} (log: {log})",
                    file=sys.stderr,
                )
                return 1
            if time.monotonic() > deadline:
                print(
                    f"error: mlflow ui did not answer on port {port} within {timeout:g} s "
                    f"(log: {log}); stopped it",
                    file=sys.stderr,
                )
                return 1
            time.sleep(0.25)
        print(f"open: {url}\n(Ctrl-C stops the dashboard)", flush=True)
        return proc.wait()
    except _Stopped as exc:
        return 128 + exc.signum
    finally:
        if proc is not None:
            stop_group(proc)
        for s, handler in before.items():
            signal.signal(s, handler)


def main(argv: list[str] | None = None) -> int:
    """``python -m freemesh.pipeline.tracking [--port N] [--timeout S]``: the dashboard on
    this store, its address printed once it answers; Ctrl-C stops it."""
    import argparse

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("--port", type=int, default=5000)
    ap.add_argument(
        "--timeout",
        type=float,
        default=START_TIMEOUT,
        help=f"seconds to wait for the server to answer (default {START_TIMEOUT:g})",
    )
    args = ap.parse_args(argv)
    return serve(args.port, args.timeout)


if __name__ == "__main__":
    sys.exit(main())
