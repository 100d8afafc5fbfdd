"""`mgu table --dask`: a cluster on 127.0.0.1 writes the local path's table, a killed worker's
training resumes where it stopped, and a scheduler that does not answer is a quick, clear error."""

from __future__ import annotations

import json
import os
import socket
import threading
import time

import pytest

distributed = pytest.importorskip("distributed", reason='the Dask engine needs `pip install -e ".[cluster]"`')

import torch  # noqa: E402

from benchmarks.cli.main import main  # noqa: E402
from benchmarks.cli.table import table_request  # noqa: E402
from benchmarks.study import cluster, engine  # noqa: E402
from benchmarks.study.run import run_table  # noqa: E402
from mgu_policy.training.state import STATE_FILE  # noqa: E402

VARIANTS = ["mgu_only", "uniform_kl"]
TIMES = ("command", "wall_clock_s", "timings_s")  # what may differ between two runs of one table


def _table_argv(tmp_path, data, where: str, *extra: str) -> list[str]:
    return ["table", "--data", str(data), "--out", str(tmp_path / where / "table1"), "--runs", str(tmp_path / where / "runs"),
            "--cache", str(tmp_path / where / "cache"), "--variants", *VARIANTS, "--epochs", "1", "--rollouts", "1",
            "--selection-rollouts", "0", "--eval-every", "1", *extra]


def _cache_keys(cache) -> list[str]:
    return sorted(p.relative_to(cache).as_posix() for p in cache.rglob("*.json"))


@pytest.mark.slow
def test_dask_local_writes_the_same_table_and_cache_keys_as_the_local_path(tmp_path, small_dataset, monkeypatch):
    from benchmarks.cli.main import parse_args

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # as on a Dask worker: float sums in the same order, the same weights
    try:
        assert run_table(table_request(parse_args(_table_argv(tmp_path, small_dataset, "local", "--workers", "1"))), "local") == 0
    finally:
        torch.set_num_threads(threads)
    monkeypatch.setattr(engine, "local_workers", lambda: 2)
    assert main(_table_argv(tmp_path, small_dataset, "dask", "--dask", "local")) == 0

    local, dask = (json.loads((tmp_path / w / "table1.json").read_text()) for w in ("local", "dask"))
    assert list(dask["rows"]) == [*VARIANTS, "blind", "expert"]  # the reference rows last
    assert dask["rows"] == local["rows"]
    assert {k: v for k, v in dask.items() if k not in TIMES} == {k: v for k, v in local.items() if k not in TIMES}
    assert set(dask["timings_s"]) == set(local["timings_s"]) == {"mgu_only_seed0", "uniform_kl_seed0"}
    keys = _cache_keys(tmp_path / "dask" / "cache")
    assert len(keys) == (2 + 2) * 5 and keys == _cache_keys(tmp_path / "local" / "cache")  # rows and floors


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address="127.0.0.1:0") as cluster, distributed.Client(cluster) as c:
        yield c


def _dies_once(marker, study, t, key):
    """`engine.train_task`, whose first attempt kills its own worker process as soon as the first
    epoch's training state is on disk; a later attempt notes the epoch it found saved."""
    state = t.run / STATE_FILE
    if not marker.exists():
        marker.write_text(str(os.getpid()))

        def die_when_saved():
            while not state.is_file():
                time.sleep(0.002)
            os._exit(1)

        threading.Thread(target=die_when_saved, daemon=True).start()
    else:
        saved = json.loads(torch.load(state, map_location="cpu", weights_only=True)["run"])["epoch"]
        (marker.parent / "resumed").write_text(json.dumps({"pid": os.getpid(), "epoch": saved}))
    return engine.train_task(study, t, key)


@pytest.mark.slow
def test_a_killed_workers_training_runs_again_and_resumes_from_its_state(tmp_path, small_dataset, client):
    study = engine.Study(small_dataset, "cpu", 0, 1, 1, tmp_path / "cache")
    t = engine.Training("mgu_only", 0, tmp_path / "runs" / "mgu_only_seed0", 3)
    marker = tmp_path / "first_attempt"
    future = client.submit(_dies_once, marker, study, t, "train-once", key="train-once")
    assert future.result(timeout=300) >= 0

    resumed = json.loads((tmp_path / "resumed").read_text())
    assert resumed["pid"] != int(marker.read_text()), "a second worker process ran it"
    assert 1 <= resumed["epoch"] < 3, "it found the dead attempt's training state"
    epochs = [json.loads(line)["epoch"] for line in (t.run / "metrics.jsonl").read_text().splitlines()]
    assert epochs == [1, 2, 3]
    assert json.loads((t.run / "summary.json").read_text())["epochs"] == 3
    assert not (t.run / ".mgu.lock").exists(), "the dead attempt's lock was taken over, then released"


def test_an_unreachable_scheduler_is_one_error_line_within_seconds(tmp_path, capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # free once closed: nobody answers there
    started = time.perf_counter()
    code = main(_table_argv(tmp_path, tmp_path / "data", "x", "--dask", f"tcp://127.0.0.1:{port}"))
    elapsed = time.perf_counter() - started
    err = capsys.readouterr().err.strip()
    assert code == 2 and elapsed < 10
    assert err.startswith(f"mgu table: error: no Dask scheduler answers at tcp://127.0.0.1:{port}")
    assert "dask scheduler" in err and "--dask local" in err and "\n" not in err
    assert not (tmp_path / "x" / "runs").exists(), "nothing was started"


@pytest.mark.parametrize("value", ["tcp://127.0.0.1", "127.0.0.1:8786", "http://host:8786", "locally"])
def test_a_dask_value_that_is_neither_local_nor_an_address_is_refused(value, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["table", "--data", "d", "--dask", value])
    assert exit_.value.code == 2
    assert "must be local or a scheduler address tcp://HOST:PORT" in capsys.readouterr().err


def test_dask_local_binds_its_workers_to_127_0_0_1(monkeypatch):
    monkeypatch.setattr(engine, "local_workers", lambda: 1)
    with engine.open_engine("local", workers=1) as dask:
        addresses = [dask.client.scheduler.address, *dask.client.scheduler_info()["workers"]]
        dashboard = dask.client.dashboard_link
    assert len(addresses) == 2 and all(a.startswith("tcp://127.0.0.1:") for a in addresses)
    assert dashboard.startswith("http://127.0.0.1:")



@pytest.mark.slow
def test_rollouts_on_dask_are_the_local_paths_rollouts_under_every_condition(tmp_path, client):
    from benchmarks.protocol.rollout import evaluate

    tasks, conditions = ["lid_opening", "ball_transport"], ["none", "blank_top"]
    local = evaluate("random", tasks, 2, conditions, workers=1, cache=tmp_path / "local", progress=False)
    on_dask = engine.DaskEngine(client).evaluate("random", tasks, 2, conditions, tmp_path / "dask")
    assert len(on_dask) == 8 and on_dask == local
    assert _cache_keys(tmp_path / "dask") == _cache_keys(tmp_path / "local")


def test_occlusion_takes_the_dask_option(tmp_path, capsys):
    code = main(["occlusion", "--runs", str(tmp_path / "runs"), "--variants", "proposed", "--dask", "tcp://127.0.0.1:9",
                 "--out", str(tmp_path / "occlusion")])
    assert code == 2 and "no Dask scheduler answers at tcp://127.0.0.1:9" in capsys.readouterr().err


@pytest.mark.parametrize("occlusion", [0, 1])
def test_a_finished_trainings_rollouts_run_before_the_trainings_still_queued(tmp_path, monkeypatch, occlusion):
    from benchmarks.study import cells as table_cells

    log = tmp_path / "order.log"  # the tasks are serialised, even in process: they write their order here

    def fake_train(study, t, key):
        with open(log, "a") as f:
            f.write(f"train {t.name}\n")
        return 0.0

    def fake_shard(study, t, task, seeds, trained, condition):
        with open(log, "a") as f:
            f.write(f"rollouts {t.name} {condition}\n")
        return 0.0

    monkeypatch.setattr(engine, "train_task", fake_train)
    monkeypatch.setattr(engine, "shard_task", fake_shard)
    monkeypatch.setattr(engine, "_read_results", lambda study, t: [])
    monkeypatch.setattr(table_cells, "occlusion_conditions", lambda: ["none", "blank_top"])
    study = engine.Study(tmp_path / "data", "cpu", 0, 1, 1, tmp_path / "cache", tasks=("lid_opening",),
                         occlusion_rollouts=occlusion)
    trainings = [engine.Training("mgu_only", s, tmp_path / f"run{s}", 1) for s in range(3)]
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,  # in-process: no socket
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as c:
        finished = [t.name for t, _, _ in engine.DaskEngine(c).run(study, trainings)]
    assert finished == ["mgu_only_seed0", "mgu_only_seed1", "mgu_only_seed2"]
    order = log.read_text().splitlines()
    shards = ["none", "blank_top"] if occlusion else ["none"]  # with --occlusion-rollouts: those too, in the cell
    per_cell = 1 + len(shards)  # each cell's training, then its shards (in any order), then the next cell
    for s, start in enumerate(range(0, len(order), per_cell)):
        assert order[start] == f"train mgu_only_seed{s}"
        assert sorted(order[start + 1:start + per_cell]) == sorted(f"rollouts mgu_only_seed{s} {c}" for c in shards)
    assert len(order) == 3 * per_cell


def _fake_peer(reply: bytes | None):
    """A listener on 127.0.0.1 that accepts and then sends `reply` once asked (None: stays silent)."""
    import threading

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(4)
    held = []

    def serve():
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            held.append(conn)
            if reply is not None:
                try:
                    conn.settimeout(1)
                    conn.recv(1024)
                except OSError:
                    pass
                conn.sendall(reply)

    threading.Thread(target=serve, daemon=True).start()
    return server, held


@pytest.mark.parametrize("reply", [None, b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n",
                                   b"SSH-2.0-OpenSSH_9.6\r\n"], ids=["silent", "http", "banner"])
def test_a_peer_that_does_not_speak_dask_is_one_line_within_the_promised_time(tmp_path, capsys, reply):
    server, held = _fake_peer(reply)
    port = server.getsockname()[1]
    started = time.perf_counter()
    try:
        code = main(_table_argv(tmp_path, tmp_path / "data", "x", "--dask", f"tcp://127.0.0.1:{port}"))
    finally:
        server.close()
        for conn in held:
            conn.close()
    elapsed = time.perf_counter() - started
    err = capsys.readouterr().err.strip()
    assert code == 2 and elapsed < cluster.CONNECT_TIMEOUT_S + 3, elapsed
    assert err.startswith(f"mgu table: error: tcp://127.0.0.1:{port} ") and "\n" not in err, err
    assert "another service" in err and "Traceback" not in err


def test_a_real_scheduler_passes_the_handshake_probe(monkeypatch):
    monkeypatch.setattr(engine, "local_workers", lambda: 1)
    with engine.open_engine("local", workers=1) as dask:
        engine.probe_scheduler(dask.client.scheduler.address, "")  # raises if it were refused
