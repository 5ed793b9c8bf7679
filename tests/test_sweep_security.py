"""The embedded Dask cluster of a sweep cannot be driven by anyone else on the machine
(issue 20, High-5): its scheduler, nannies and workers speak TLS with this run's own
credentials and accept no peer without them; it has no dashboard unless asked, and then on
127.0.0.1 only. "Another local user" is a client without the run's credentials: a plain TCP
client, a TLS client without a certificate, and one with a certificate of another CA."""

from __future__ import annotations

import asyncio
import contextlib

import pytest

distributed = pytest.importorskip("distributed")
pytest.importorskip("cryptography")

from distributed.security import Security  # noqa: E402

from stable_transport.sweep import engine  # noqa: E402

REFUSED = (OSError, TimeoutError, ValueError, TypeError)
"""What Dask raises when it cannot connect (a TLS handshake refused is an OSError or a time
out of the connection attempts)."""


def _wrote(path) -> None:
    with open(path, "w") as fh:
        fh.write("ran as the sweep's user\n")


def _loop_did_not_start(exc: AssertionError) -> bool:
    """Distributed's own ``LoopRunner`` gave up waiting 10 s for the client's IO-loop thread
    (seen once in a CI run, load about 2.6): the client never started, so it proves nothing
    either way."""
    tb = exc.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    return tb is not None and tb.tb_frame.f_code.co_name == "_start_unlocked"


def _try_to_run(address: str, security, path) -> str:
    """Connect as another user would and try to run code on the workers: what happened. A
    client whose own IO loop did not start is made again (three tries)."""
    for _ in range(3):
        try:
            client = distributed.Client(address, security=security, timeout=3)
            break
        except REFUSED as exc:
            return f"refused ({type(exc).__name__})"
        except AssertionError as exc:
            if not _loop_did_not_start(exc):
                raise
    else:
        return "the client's IO loop never started"
    with contextlib.closing(client):
        try:
            client.run(_wrote, str(path))
        except Exception as exc:  # noqa: BLE001 - any refusal will do
            return f"run refused ({type(exc).__name__})"
    return "ran"


def _rpc_refused(address: str, security) -> bool:
    """A direct message to a nanny or worker without the credentials fails."""
    from distributed.core import rpc

    async def ask():
        async with rpc(address, connection_args=security.get_connection_args("client"),
                       timeouts={"connect": 3}) as r:
            return await r.identity()

    try:
        asyncio.run(ask())
    except REFUSED:
        return True
    return False


def test_a_client_without_the_credentials_cannot_connect_or_run(tmp_path):
    with engine.dask_client(None, 1) as client:
        address = client.scheduler.address
        info = client.scheduler_info()
        peers = [w for w in info["workers"]] + [w["nanny"] for w in info["workers"].values()
                                                 if w.get("nanny")]
        host_port = address.split("://", 1)[1]
        assert client.run(lambda: 1)  # the sweep's own client works
        attempts = {
            "plain tcp": _try_to_run(f"tcp://{host_port}", None, tmp_path / "a"),
            "tls, no certificate": _try_to_run(
                address, Security(require_encryption=True, tls_ca_file=None), tmp_path / "b"),
            "tls, another CA": _try_to_run(address, Security.temporary(), tmp_path / "c"),
        }
        assert all(a.startswith(("refused", "run refused")) for a in attempts.values()), attempts
        assert not any((tmp_path / n).exists() for n in "abc")
        assert address.startswith("tls://127.0.0.1:"), address
        http = info.get("services", {}).get("dashboard")  # Dask's HTTP server: no pages
        assert http is None or (_listening(http) == {"0100007F"}
                                and {_get(http, p) for p in PAGES} == {404}), http
        assert peers and all(p.startswith("tls://127.0.0.1:") for p in peers), peers
        other = Security.temporary()
        assert all(_rpc_refused(p, other) for p in peers)
        assert all(_rpc_refused("tcp://" + p.split("://", 1)[1], Security()) for p in peers)


PAGES = ("/status", "/info/main/workers.html", "/json/identity.json", "/metrics", "/health")
"""Pages of Dask's HTTP server: dashboard, worker listing, identity, metrics, health."""


def _get(port: int, path: str) -> int:
    import urllib.error
    import urllib.request

    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}{path}", timeout=30) as r:
            return r.status
    except urllib.error.HTTPError as exc:
        return exc.code


def _listening(port: int) -> set[str]:
    """The local addresses (hex, as in /proc/net/tcp) of the sockets listening on ``port``."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with contextlib.suppress(OSError), open(table) as fh:
            for line in fh.readlines()[1:]:
                local, state = line.split()[1], line.split()[3]
                addr, p = local.rsplit(":", 1)
                if state == "0A" and int(p, 16) == port:
                    found.add(addr)
    return found


@pytest.mark.skipif(not __import__("os").path.exists("/proc/net/tcp"), reason="Linux /proc")
def test_a_dashboard_only_when_asked_and_on_127_0_0_1():
    with engine.dask_client(None, 1, dashboard=True) as client:
        port = client.scheduler_info()["services"]["dashboard"]
        assert _listening(port) == {"0100007F"}  # 127.0.0.1 only, not 0.0.0.0 or ::
        assert _get(port, "/status") == 200
