"""zenoh access control from a node's config: a denied key does not arrive, the rest does.

Three real sessions on loopback: ``guard`` (with the ACL from a TOML
``[transport.zenoh.access_control]`` table) listens; ``stranger`` and ``friend``
connect to it, each with a fixed zenoh id. The rule denies, at the guard's ingress,
puts on ``eica/t/command/**`` from the stranger's id only.
"""

from __future__ import annotations

import tomllib

import anyio
import pytest
from zenoh_helpers import Recorder, free_port, synced

from eica_async import Codec, ConfigError, Sample
from transports.zenoh import ZenohSettings, ZenohTransport

pytestmark = pytest.mark.zenoh

STRANGER, FRIEND = "e1ca0001", "e1ca0002"  # zenoh ids are hex
ACL = f"""
[access_control]
enabled = true
default_permission = "allow"

[[access_control.rules]]
id = "no-commands"
permission = "deny"
flows = ["ingress"]
messages = ["put"]
key_exprs = ["eica/t/command/**"]

[[access_control.subjects]]
id = "stranger"
zids = ["{STRANGER}"]

[[access_control.policies]]
rules = ["no-commands"]
subjects = ["stranger"]
"""
N = 20


def settings(table: dict[str, object]) -> ZenohSettings:
    return ZenohSettings.from_mapping(table, "acl.toml")


@pytest.mark.anyio
async def test_a_denied_key_does_not_arrive_from_that_subject_and_the_rest_does() -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    acl = tomllib.loads(ACL)["access_control"]
    guard = ZenohTransport(settings({"listen": [endpoint], "access_control": acl}), Codec())
    stranger = ZenohTransport(settings({"listen": [], "connect": [endpoint],
                                        "extra": {"id": STRANGER}}), Codec())
    friend = ZenohTransport(settings({"listen": [], "connect": [endpoint],
                                      "extra": {"id": FRIEND}}), Codec())
    got = Recorder()
    with anyio.fail_after(30):
        await guard.start()
        try:
            await stranger.start()
            await friend.start()
            guard.subscribe("eica/t/**", got)
            await synced(guard, stranger)
            await synced(guard, friend)
            got.items.clear()
            for i in range(N):
                stranger.publish("eica/t/command/head", Sample(float(i), {"who": 1.0}))
                stranger.publish("eica/t/sensor/head", Sample(float(i), {"who": 1.0}))
                friend.publish("eica/t/command/head", Sample(float(i), {"who": 2.0}))
            # Everything allowed arrives; the stranger's commands, sent between its
            # sensor samples, would have arrived before its last one (one link, in order).
            await got.until(lambda items: sum(_last(items)) == 2)
        finally:
            await friend.aclose()
            await stranger.aclose()
            await guard.aclose()

    seen = {(key, msg.values["who"]) for key, msg in got.items}
    assert seen == {("eica/t/sensor/head", 1.0), ("eica/t/command/head", 2.0)}
    counts = {k: sum((key, msg.values["who"]) == k for key, msg in got.items) for k in seen}
    assert counts == {("eica/t/sensor/head", 1.0): N, ("eica/t/command/head", 2.0): N}
    # Denied at the guard's ingress: never delivered, so nothing was rejected either.
    assert guard.stats.rejected == 0


def _last(items: list[tuple[str, Sample]]) -> tuple[bool, bool]:
    stamps = {(k, m.values["who"]): m.stamp for k, m in items}
    return (stamps.get(("eica/t/sensor/head", 1.0)) == N - 1,
            stamps.get(("eica/t/command/head", 2.0)) == N - 1)


@pytest.mark.parametrize(("change", "key"), [
    ({"policies": [{"rules": ["no-such-rule"], "subjects": ["stranger"]}]},
     "transport.zenoh.access_control.policies[0].rules"),
    ({"policies": [{"rules": ["no-commands"], "subjects": ["nobody"]}]},
     "transport.zenoh.access_control.policies[0].subjects"),
    ({"subjects": None}, "transport.zenoh.access_control.subjects"),
])
def test_what_zenoh_would_refuse_at_open_is_refused_at_load_with_its_key(
        change: dict[str, object], key: str) -> None:
    acl = {**tomllib.loads(ACL)["access_control"], **change}
    acl = {k: v for k, v in acl.items() if v is not None}
    with pytest.raises(ConfigError) as err:
        settings({"access_control": acl})
    assert err.value.key == key
