"""TLS and mutual TLS: the right CA joins, a wrong CA or a missing certificate does not."""

from __future__ import annotations

import shutil
import subprocess
from contextlib import AsyncExitStack
from pathlib import Path

import anyio
import pytest
from zenoh_helpers import PATIENCE_S, Recorder, eventually, free_port, synced

from eica_async import Codec, Sample
from transports.zenoh import TlsSettings, ZenohSettings, ZenohTransport

pytestmark = [
    pytest.mark.zenoh, pytest.mark.anyio,
    pytest.mark.skipif(shutil.which("openssl") is None,
                       reason="needs the openssl CLI to make test certificates "
                              "(the `cryptography` package is not installed)"),
]


EC_KEY = ("-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1")  # fast to make


def _openssl(*args: str, cwd: Path) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True, timeout=120)


def make_ca(d: Path, name: str) -> None:
    _openssl("req", "-x509", *EC_KEY, "-nodes", "-days", "2",
             "-subj", f"/CN={name}", "-keyout", f"{name}.key", "-out", f"{name}.pem", cwd=d)


def make_cert(d: Path, ca: str, name: str) -> None:
    (d / f"{name}.ext").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\n")
    _openssl("req", *EC_KEY, "-nodes", "-subj", f"/CN={name}",
             "-keyout", f"{name}.key", "-out", f"{name}.csr", cwd=d)
    _openssl("x509", "-req", "-in", f"{name}.csr", "-CA", f"{ca}.pem", "-CAkey", f"{ca}.key",
             "-CAcreateserial", "-days", "2", "-extfile", f"{name}.ext", "-out", f"{name}.pem",
             cwd=d)


@pytest.fixture(scope="module")
def certs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("certs")
    make_ca(d, "ca")
    make_ca(d, "rogue")
    make_cert(d, "ca", "node")
    make_cert(d, "ca", "client")
    make_cert(d, "rogue", "imposter")
    return d


def tls(d: Path, ca: str, cert: str | None = None, mutual: bool = False) -> TlsSettings:
    return TlsSettings(root_ca=str(d / f"{ca}.pem"),
                       certificate=str(d / f"{cert}.pem") if cert else None,
                       private_key=str(d / f"{cert}.key") if cert else None, mutual=mutual)


async def joins(server: ZenohTransport, client: ZenohTransport) -> bool:
    """Whether ``client`` connects within a bounded time (a refusal shows as no peer)."""
    with anyio.move_on_after(1.0):
        await eventually(lambda: bool(client.session.info.peers_zid()))
        return True
    return False


@pytest.mark.parametrize("mutual", [False, True])
async def test_tls_pair_talks_and_strangers_cannot_join(certs: Path, mutual: bool) -> None:
    port = free_port()
    server_tls = tls(certs, "ca", "node", mutual=mutual)
    async with AsyncExitStack() as stack:
        async def node(**kw: object) -> ZenohTransport:
            t = ZenohTransport(ZenohSettings(**kw), Codec())  # type: ignore[arg-type]
            await t.start()
            stack.push_async_callback(t.aclose)
            return t

        server = await node(listen=(f"tls/127.0.0.1:{port}",), tls=server_tls)
        connect = (f"tls/localhost:{port}",)
        friend = await node(listen=(), connect=connect,
                            tls=tls(certs, "ca", "client" if mutual else None, mutual=mutual))
        rec = Recorder()
        server.subscribe("eica/t/sensor/*", rec)
        await synced(server, friend)
        friend.publish("eica/t/sensor/x", Sample(stamp=7.0, values={}))
        with anyio.fail_after(PATIENCE_S):
            await rec.until(lambda items: any(m.stamp == 7.0 for _, m in items))

        wrong_ca = await node(listen=(), connect=connect, tls=tls(certs, "rogue", "imposter"))
        assert not await joins(server, wrong_ca)
        if mutual:
            no_cert = await node(listen=(), connect=connect, tls=tls(certs, "ca"))
            assert not await joins(server, no_cert)
            imposter = await node(listen=(), connect=connect, tls=TlsSettings(
                root_ca=str(certs / "ca.pem"), certificate=str(certs / "imposter.pem"),
                private_key=str(certs / "imposter.key"), mutual=True))
            assert not await joins(server, imposter)
        assert len(server.session.info.peers_zid()) == 1
