"""Connecting `mgu table` to a Dask cluster: a local one on 127.0.0.1, or a scheduler's address
probed first, so that a peer that is not Dask is one clear line within CONNECT_TIMEOUT_S."""

from __future__ import annotations

import os
import socket
import struct
import sys
from collections.abc import Iterator
from contextlib import contextmanager

CONNECT_TIMEOUT_S = 6  # how long a scheduler may take to answer
MAX_HANDSHAKE_BYTES = 1 << 24  # a scheduler's first message is a few hundred bytes
INSTALL_HINT = 'pip install -e ".[cluster]"'


class ClusterError(RuntimeError):
    """Dask is not installed, its scheduler does not answer, or its workers cannot do the work."""


@contextmanager
def local_cluster(workers: int) -> Iterator:
    """A `distributed.Client` of a `LocalCluster` of `workers` single-threaded worker processes, the
    scheduler and its HTTP servers (the dashboard, where bokeh is installed) on 127.0.0.1."""
    distributed = _import_distributed()
    with distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address="127.0.0.1:0") as cluster, \
            distributed.Client(cluster) as client:
        yield client


def local_workers() -> int:
    """How many workers `--dask local` starts: one per core."""
    return os.cpu_count() or 1


def connect(address: str):
    """A `distributed.Client` of the scheduler at `address` (tcp://HOST:PORT).

    Raises:
        ClusterError: no scheduler answers there within CONNECT_TIMEOUT_S seconds.
    """
    distributed = _import_distributed()
    start_one = ("start one with `dask scheduler --host HOST` and workers with `dask worker tcp://HOST:8786 "
                 "--nthreads 1`, or use --dask local")
    probe_scheduler(address, start_one)
    try:
        return distributed.Client(address, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError) as err:
        raise ClusterError(f"no Dask scheduler answers at {address} (waited {CONNECT_TIMEOUT_S} s); {start_one}") from err
    except (MemoryError, ValueError, EOFError) as err:  # bytes that are not Dask's, read as a message length
        raise ClusterError(f"{address} does not speak Dask's protocol ({type(err).__name__}); {start_one}") from None


def probe_scheduler(address: str, fix: str) -> None:
    """Refuse, within CONNECT_TIMEOUT_S, a peer at ``tcp://HOST:PORT`` that is not a Dask scheduler.

    A scheduler writes its handshake as soon as a connection opens: an 8-byte little-endian
    length, then that many bytes. A peer that accepts and stays silent (or waits for a request,
    as a web server does) would otherwise hold `distributed.Client` far past its timeout, and one
    that writes something else (a banner) would be read as a message of absurd length.

    Raises:
        ClusterError: nobody listens there, the peer sends no handshake in time, or not Dask's.
    """
    host, _, port = address.removeprefix("tcp://").rpartition(":")
    try:
        peer = socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_TIMEOUT_S)
    except (OSError, ValueError) as err:
        raise ClusterError(f"no Dask scheduler answers at {address} ({err}); {fix}") from None
    with peer:
        try:
            head = b""
            while len(head) < 8:
                chunk = peer.recv(8 - len(head))
                if not chunk:
                    break
                head += chunk
        except TimeoutError:
            raise ClusterError(f"{address} accepted the connection but sent no Dask handshake within "
                               f"{CONNECT_TIMEOUT_S} s: is another service listening on that port? {fix}") from None
        except OSError as err:
            raise ClusterError(f"no Dask scheduler answers at {address} ({err}); {fix}") from None
    if len(head) < 8 or not 0 < struct.unpack("<Q", head)[0] < MAX_HANDSHAKE_BYTES:
        raise ClusterError(f"{address} does not speak Dask's protocol (its first bytes: {head[:8]!r}); is another "
                           f"service listening on that port? {fix}")


def check_workers(client, where: str) -> None:
    """Every worker runs this project's code (the code the rollout cache keys hash)."""
    from benchmarks.protocol.agents import code_fingerprint

    try:
        theirs = client.run(code_fingerprint)
    except ImportError as err:
        raise ClusterError(f"the workers of {where} cannot import this project ({err}); start them from "
                           f"this checkout's venv (`{INSTALL_HINT}`)") from err
    if not theirs:
        print(f"mgu table: no Dask worker has joined {where} yet; the tasks wait for one", file=sys.stderr)
    mine = code_fingerprint()
    other = sorted(worker for worker, fingerprint in theirs.items() if fingerprint != mine)
    if other:
        raise ClusterError(f"worker(s) {', '.join(other)} of {where} run other code than this checkout "
                           "(kitchen_sim/, assets/, mgu_policy/ or the runner differ); start every worker "
                           "from the same checkout")


def _import_distributed():
    try:
        import distributed
    except ImportError as err:
        raise ClusterError(f"--dask needs Dask, which is not installed: {INSTALL_HINT}") from err
    return distributed
