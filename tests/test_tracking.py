"""MLflow tracking: runs linked by tags, series logged, and failures never stop a stage."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

mlflow = pytest.importorskip("mlflow")

from freemesh.pipeline.tracking import StageRun, flatten, run_name  # noqa: E402


def test_runs_are_tagged_and_series_logged(tmp_path, monkeypatch):
    uri = f"sqlite:///{tmp_path / 'm.db'}"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "params.yaml").write_text("a2c: {episodes: 3}\n")
    with StageRun("a2c_sampling", {"a2c": {"episodes": 3}}) as run:
        run.log_series({"a2c/return": [(0, 1.0), (1, 2.0), (2, 3.5)]})
        run.log_metrics({"a2c/last": 3.5})
    mlflow.set_tracking_uri(uri)
    runs = mlflow.search_runs(experiment_names=["freemesh"], filter_string="tags.kind = 'stage'")
    assert list(runs["tags.stage"]) == ["a2c_sampling"]
    assert runs["tags.pipeline"].iloc[0].startswith("params-")  # the params.yaml hash
    assert runs["params.a2c.episodes"].iloc[0] == "3"
    history = mlflow.tracking.MlflowClient().get_metric_history(run.run_id, "a2c/return")
    assert [m.value for m in history] == [1.0, 2.0, 3.5]


@pytest.mark.parametrize("kind", ["directory", "scheme"])
def test_a_tracking_failure_warns_once_and_the_stage_goes_on(tmp_path, monkeypatch, capsys, kind):
    # A store that cannot be opened: a directory where the database file should be, or a
    # tracking server address MLflow cannot use.
    (tmp_path / "db").mkdir()
    uri = f"sqlite:///{tmp_path / 'db'}" if kind == "directory" else "nosuchscheme://host/x"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
    monkeypatch.chdir(tmp_path)
    done = []
    with StageRun("fnn_train", {"fnn": {"lr": 0.1}}) as run:
        run.log_metrics({"fnn/loss": 1.0})
        run.log_artifact(tmp_path / "nothing.txt")
        done.append(True)
    assert done == [True] and not run.enabled
    err = capsys.readouterr().err
    assert err.count("warning: MLflow tracking failed") == 1


def test_switched_off_by_environment(monkeypatch):
    monkeypatch.setenv("FREEMESH_TRACKING", "0")
    with StageRun("x") as run:
        run.log_metrics({"a": 1.0})
    assert run.run_id is None


def test_flatten():
    assert flatten({"a": {"b": 1, "c": {"d": 2}}, "e": 3}) == {"a.b": 1, "a.c.d": 2, "e": 3}


def test_sweep_table_reads_only_the_sweeps_jobs(tmp_path, monkeypatch):
    from freemesh.assess.evaluation import SEVEN
    from freemesh.pipeline.sweep_tables import sweep_table

    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'm.db'}")
    monkeypatch.setenv("FREEMESH_SHARED", str(tmp_path / "no_shared"))
    monkeypatch.chdir(tmp_path)
    (tmp_path / "params.yaml").write_text("fnn: {}\n")
    jobs = [
        ("sweep: extraction.threshold=0.5", 0.5, 0.80),
        ("sweep: extraction.threshold=0.8", 0.8, 0.85),
    ]
    # The main pipeline's evaluate run (other domains) must not enter the table.
    jobs.append(("", 0.7, 0.99))
    for name, threshold, eq in jobs:
        monkeypatch.setenv("DVC_EXP_NAME", name)
        if not name:
            monkeypatch.delenv("DVC_EXP_NAME")
        with StageRun("evaluate", {"extraction": {"threshold": threshold}}) as run:
            run.log_metrics({f"eval/mean/{m}": eq for m in SEVEN})
    table = sweep_table("threshold")
    assert list(table.columns) == ["ours 0.5", "ours 0.8"]
    assert "domains_meshed" in table.index
    assert table.loc["element_quality", "ours 0.5"] == pytest.approx(0.80)
    assert table.loc["taper", "ours 0.8"] == pytest.approx(0.85)
    with pytest.raises(ValueError, match=r"fnn\.hidden"):
        sweep_table("arch")


def test_a_stage_stopped_by_sigterm_ends_its_run_as_killed(tmp_path):
    uri = f"sqlite:///{tmp_path / 'm.db'}"
    (tmp_path / "params.yaml").write_text("a2c: {}\n")
    script = textwrap.dedent(
        """
        import time
        from freemesh.pipeline.tracking import StageRun
        with StageRun("a2c_sampling") as run:
            print("started", flush=True)
            time.sleep(60)
        """
    )
    env = dict(os.environ, MLFLOW_TRACKING_URI=uri)
    proc = subprocess.Popen(
        [sys.executable, "-c", script], cwd=tmp_path, env=env, stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout.readline().strip() == "started"
    time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == 128 + signal.SIGTERM
    mlflow.set_tracking_uri(uri)
    runs = mlflow.search_runs(experiment_names=["freemesh"], filter_string="tags.kind = 'stage'")
    assert list(runs["status"]) == ["KILLED"]


def test_the_stages_of_one_pipeline_nest_under_one_pipeline_run(tmp_path, monkeypatch):
    uri = f"sqlite:///{tmp_path / 'm.db'}"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
    monkeypatch.setenv("DVC_EXP_NAME", "sweep: fnn.hidden=[64,64]")
    monkeypatch.chdir(tmp_path)
    (tmp_path / "params.yaml").write_text("profile: default\nfnn: {hidden: [64, 64]}\n")
    with StageRun("fnn_train", {"fnn": {"hidden": [64, 64]}}) as first:
        pass
    with StageRun("evaluate") as second:
        second.log_to_pipeline({"eval/mean/singularity": 50.0})
    assert first.parent_id == second.parent_id is not None
    (tmp_path / "params.yaml").write_text("profile: default\nfnn: {hidden: [256, 256]}\n")
    monkeypatch.setenv("DVC_EXP_NAME", "sweep: fnn.hidden=[256,256]")
    with StageRun("fnn_train") as other:
        pass
    assert other.parent_id != first.parent_id
    monkeypatch.setenv("DVC_EXP_NAME", "teary-keek")  # dvc exp run names its experiments
    assert run_name() == "profile=default (experiment teary-keek)"
    monkeypatch.delenv("DVC_EXP_NAME")
    assert run_name().startswith("profile=default (")
    client = mlflow.tracking.MlflowClient(uri)
    parent = client.get_run(first.parent_id)
    assert parent.data.tags["kind"] == "pipeline"
    assert parent.data.tags["mlflow.runName"] == "sweep: fnn.hidden=[64,64]"
    assert parent.data.params["fnn.hidden"] == "[64, 64]"  # every parameter, for comparing
    assert parent.data.metrics["eval/mean/singularity"] == 50.0
    for run in (first, second):
        assert client.get_run(run.run_id).data.tags["mlflow.parentRunId"] == first.parent_id
    exp = client.get_experiment_by_name("freemesh")
    assert exp.tags["mlflow.experimentKind"] == "custom_model_development"


def test_the_dashboard_address_opens_the_runs_table(tmp_path, monkeypatch):
    from freemesh.pipeline.tracking import dashboard_url

    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'm.db'}")
    url = dashboard_url(5001)
    assert url.startswith("http://127.0.0.1:5001/#/experiments/")
    assert url.endswith("/runs?workflowType=machine_learning")


def test_a_pipeline_run_spans_its_stages(tmp_path, monkeypatch):
    uri = f"sqlite:///{tmp_path / 'm.db'}"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "params.yaml").write_text("profile: quick\n")
    client = mlflow.tracking.MlflowClient(uri)
    with StageRun("a2c_sampling") as first:
        time.sleep(0.3)
        # While a stage runs, so does its pipeline.
        assert client.get_run(first.parent_id).info.status == "RUNNING"
    with StageRun("fnn_train") as second:
        time.sleep(0.3)
    parent = client.get_run(first.parent_id).info
    stages = [client.get_run(r.run_id).info for r in (first, second)]
    assert second.parent_id == first.parent_id
    assert parent.start_time <= min(s.start_time for s in stages)
    assert parent.end_time >= max(s.end_time for s in stages)
    assert parent.end_time - parent.start_time >= 600  # ms: both stages, not a moment
    assert parent.status == "FINISHED"


def test_artifacts_of_a_local_store_stay_beside_it(tmp_path, monkeypatch):
    # `dvc exp run --temp` runs in a copy DVC deletes: MLflow's default ./mlruns would go too.
    from freemesh.pipeline.tracking import artifact_location

    db = tmp_path / "store" / "m.db"
    db.parent.mkdir()
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{db}")
    work = tmp_path / "elsewhere"
    work.mkdir()
    monkeypatch.chdir(work)
    (work / "params.yaml").write_text("profile: quick\n")
    (work / "report.md").write_text("# report\n")
    with StageRun("evaluate") as run:
        run.log_artifact(work / "report.md")
    assert (tmp_path / "store" / "mlruns").is_dir() and not (work / "mlruns").exists()
    assert list((tmp_path / "store" / "mlruns").rglob("report.md"))
    assert artifact_location("http://host:5000") is None


# --- the dashboard, with a stand-in for `mlflow ui` (which takes 10-60 s to answer)

FAKE_SERVER = textwrap.dedent(
    """
    import http.server, os, subprocess, sys, time

    port, delay, pids = int(sys.argv[1]), sys.argv[2], sys.argv[3]
    # A worker process of its own, as `mlflow ui` starts uvicorn and job runners.
    worker = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
    with open(pids, "w") as f:
        f.write(f"{os.getpid()} {worker.pid}")
    if delay == "fail":
        sys.exit(3)
    time.sleep(float(delay))

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            self.send_response(200)
            self.end_headers()
            self.wfile.write(b"ok")

        def log_message(self, *args):
            pass

    server = http.server.HTTPServer(("127.0.0.1", port), Handler)
    open(pids + ".listening", "w").close()
    server.serve_forever()
    """
)
DASHBOARD = textwrap.dedent(
    """
    import sys
    from freemesh.pipeline import tracking

    fake, delay, pids, port, timeout = sys.argv[1:6]
    tracking.server_command = lambda uri, p: [sys.executable, fake, str(p), delay, pids]
    sys.exit(tracking.main(["--port", port, "--timeout", timeout]))
    """
)


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _running(pid: int) -> bool:
    """Alive and not a zombie (an orphan's exit status may wait for a lazy init)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _dashboard(tmp_path, delay: str, timeout: float = 30.0):
    (tmp_path / "fake.py").write_text(FAKE_SERVER)
    port = _free_port()
    pids = tmp_path / "pids"
    env = dict(os.environ, MLFLOW_TRACKING_URI=f"sqlite:///{tmp_path / 'm.db'}")
    args = [str(tmp_path / "fake.py"), delay, str(pids), str(port), str(timeout)]
    proc = subprocess.Popen(
        [sys.executable, "-c", DASHBOARD, *args],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    return proc, port, pids


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads /proc")
@pytest.mark.parametrize("stop", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP])
def test_the_dashboard_prints_its_address_once_it_answers_and_stops_all_of_it(tmp_path, stop):
    from freemesh.pipeline.tracking import answers

    proc, port, pids = _dashboard(tmp_path, delay="2")
    try:
        lines = []
        for line in proc.stdout:
            lines.append(line)
            if line.startswith("open:"):
                # printed only once the (slow) server listens, and it answers
                assert (tmp_path / "pids.listening").exists()
                assert answers(f"http://127.0.0.1:{port}/")
                break
        assert lines and lines[-1].startswith(f"open: http://127.0.0.1:{port}/#/experiments/")
        server, worker = map(int, pids.read_text().split())
        assert _running(server) and _running(worker)
        proc.send_signal(stop)
        assert proc.wait(timeout=30) == 128 + stop
    finally:
        proc.kill()
        proc.wait()
    # the server and the worker it started are gone; nothing answers on the port
    deadline = time.monotonic() + 5
    while (_running(server) or _running(worker)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _running(server) and not _running(worker)
    assert not answers(f"http://127.0.0.1:{port}/", timeout=1)


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads /proc")
@pytest.mark.parametrize(
    ("delay", "timeout", "message"),
    [("60", 3.0, "did not answer on port"), ("fail", 30.0, "ended (status 3) before it answered")],
)
def test_a_dashboard_that_does_not_answer_is_one_error_line(tmp_path, delay, timeout, message):
    proc, port, pids = _dashboard(tmp_path, delay=delay, timeout=timeout)
    try:
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 1
    assert "open:" not in out
    # one error line (a new store adds MLflow's own INFO lines about creating its tables)
    (line,) = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert line == err.strip().splitlines()[-1]
    assert line.startswith("error: mlflow ui ") and message in line
    for pid in map(int, pids.read_text().split()):
        assert not _running(pid)


def test_the_dashboard_refuses_a_port_in_use(tmp_path):
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        env = dict(os.environ, MLFLOW_TRACKING_URI=f"sqlite:///{tmp_path / 'm.db'}")
        proc = subprocess.run(
            [sys.executable, "-m", "freemesh.pipeline.tracking", "--port", str(port)],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )
    assert proc.returncode == 1
    assert proc.stderr.strip() == f"error: port {port} is in use (a dashboard running? --port N)"
    assert not (tmp_path / "m.db").exists()  # refused before anything was made
