"""`talkbots secure init DIR`: a CA, a certificate per process, and the router's access control.

Every process of a secure troupe connects to a router over mutual TLS with its own certificate,
whose common name is the process's id (world, leader, f1, ..., dashboard, launcher; the router's
own is `router`). The router's access control, default deny, lets:

- the world publish reinforcement, run control, world state and every robot's turn (its
  readings, and the cue in the leader's), and no robot's keys;
- each robot publish only on its own keys (action, radio, table, status) and hold only its own
  presence token;
- the dashboard and the launcher read and announce their own presence, nothing else;
- every certificate read what its process subscribes to: a robot only its own turn (and a
  follower the followers' turn), the leader's radio, run control and reinforcement (never
  the world state, which tells the cue);

and nobody else (no certificate, or one of another CA) connects at all.
"""

from __future__ import annotations

import datetime as dt
import ipaddress
import json
import os
from pathlib import Path
from typing import Any

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from schemas.names import LEADER_ID, WORLD_ID, robot_ids

ROUTER_ID, DASHBOARD_ID, LAUNCHER_ID = "router", "dashboard", "launcher"
VALIDITY = dt.timedelta(days=825)
MANIFEST = "manifest.json"
ACL_FILE = "acl.json5"
RUN = "talkbots/*"
ROBOT_TOPICS = (
    "action",
    "radio/tx",
    "radio/stats",
    "radio/stats/live",
    "table",
    "table/live",
    "status",
    "lcd",
)


def _key() -> ec.EllipticCurvePrivateKey:
    return ec.generate_private_key(ec.SECP256R1())


def _write_key(path: Path, key: ec.EllipticCurvePrivateKey) -> None:
    data = key.private_bytes(
        serialization.Encoding.PEM,
        serialization.PrivateFormat.PKCS8,
        serialization.NoEncryption(),
    )
    # Owner-only from the start: the key is never readable by others, not even briefly.
    descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(descriptor, "wb") as file:
        file.write(data)


def _name(common_name: str) -> x509.Name:
    return x509.Name(
        [
            x509.NameAttribute(NameOID.ORGANIZATION_NAME, "talkbots"),
            x509.NameAttribute(NameOID.COMMON_NAME, common_name),
        ]
    )


def _certificate(
    subject: str,
    key: ec.EllipticCurvePrivateKey,
    *,
    issuer: x509.Name | None = None,
    signer: ec.EllipticCurvePrivateKey | None = None,
    hosts: tuple[str, ...] = (),
) -> x509.Certificate:
    now = dt.datetime.now(dt.UTC)
    builder = (
        x509.CertificateBuilder()
        .subject_name(_name(subject))
        .issuer_name(issuer or _name(subject))
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5))
        .not_valid_after(now + VALIDITY)
    )
    if signer is None:  # the CA itself
        builder = builder.add_extension(
            x509.BasicConstraints(ca=True, path_length=0), critical=True
        ).add_extension(
            # A CA signs certificates and revocation lists, nothing else.
            x509.KeyUsage(**dict.fromkeys(KEY_USAGES, False), key_cert_sign=True, crl_sign=True),
            critical=True,
        )
        return builder.sign(key, hashes.SHA256())
    # A leaf (never a CA: rustls refuses a CA certificate as an end entity), good for both ends
    # of a link, named by the process id and by the hosts a router is reached at.
    names: list[x509.GeneralName] = [x509.DNSName(subject)]
    for host in hosts:
        try:
            names.append(x509.IPAddress(ipaddress.ip_address(host)))
        except ValueError:
            names.append(x509.DNSName(host))
    builder = (
        builder.add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(
            x509.ExtendedKeyUsage(
                [ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]
            ),
            critical=False,
        )
        .add_extension(x509.SubjectAlternativeName(names), critical=False)
    )
    return builder.sign(signer, hashes.SHA256())


#: x509.KeyUsage's flags but the two a CA sets.
KEY_USAGES = (
    "digital_signature",
    "content_commitment",
    "key_encipherment",
    "data_encipherment",
    "key_agreement",
    "encipher_only",
    "decipher_only",
)


def _write_certificate(path: Path, certificate: x509.Certificate) -> None:
    path.write_bytes(certificate.public_bytes(serialization.Encoding.PEM))


def _allow(rule_id: str, messages: list[str], flows: list[str], keys: list[str]) -> dict[str, Any]:
    return {
        "id": rule_id,
        "permission": "allow",
        "messages": messages,
        "flows": flows,
        "key_exprs": keys,
    }


def watching_rules() -> list[dict[str, Any]]:
    """What every process may do: learn who listens, and see who is present."""
    everything, presence = f"{RUN}/**", f"{RUN}/alive/**"
    return [
        # Declarations about who listens travel to everyone, or publishers would not know
        # where to send; they carry no data.
        _allow(
            "interest",
            ["declare_subscriber", "declare_liveliness_subscriber"],
            ["egress"],
            [everything],
        ),
        _allow(
            "see-presence",
            ["declare_liveliness_subscriber", "liveliness_query"],
            ["ingress"],
            [presence],
        ),
        _allow("hear-presence", ["liveliness_token"], ["egress"], [presence]),
    ]


def access_control(robots: list[str]) -> dict[str, Any]:
    """The router's `access_control` block for a troupe of these robot ids.

    ingress: what a process sends the router; egress: what the router sends a process.
    """
    everything = f"{RUN}/**"
    rules = [
        *watching_rules(),
        _allow("read-all", ["declare_subscriber"], ["ingress"], [everything]),
        _allow("receive-all", ["put", "delete"], ["egress"], [everything]),
        _allow(
            "world-publish",
            ["put", "delete"],
            ["ingress"],
            [f"{RUN}/world/**", f"{RUN}/robot/*/turn"],
        ),
        _allow("world-present", ["liveliness_token"], ["ingress"], [f"{RUN}/alive/{WORLD_ID}/*"]),
        _allow(
            "dashboard-present", ["liveliness_token"], ["ingress"], [f"{RUN}/alive/dashboard-$*/*"]
        ),
    ]
    subjects = [
        {"id": name, "cert_common_names": [name]}
        for name in (WORLD_ID, DASHBOARD_ID, LAUNCHER_ID, *robots)
    ]
    watching = ["interest", "see-presence", "hear-presence", "read-all", "receive-all"]
    policies = [
        {
            "id": "world",
            "subjects": [WORLD_ID],
            "rules": [*watching, "world-publish", "world-present"],
        },
        {"id": "dashboard", "subjects": [DASHBOARD_ID], "rules": [*watching, "dashboard-present"]},
        {
            "id": "launcher",
            "subjects": [LAUNCHER_ID],
            "rules": ["interest", "see-presence", "hear-presence"],
        },
    ]
    for robot in robots:
        robot_keys = [f"{RUN}/robot/{robot}/{topic}" for topic in ROBOT_TOPICS]
        reads = [
            f"{RUN}/world/control",
            f"{RUN}/world/reinforcement",
            f"{RUN}/robot/{robot}/turn",
            f"{RUN}/robot/leader/radio/tx",
        ]
        if robot != LEADER_ID:
            reads.append(f"{RUN}/world/turn")
        rules += [
            _allow(f"{robot}-publish", ["put", "delete"], ["ingress"], robot_keys),
            _allow(
                f"{robot}-present", ["liveliness_token"], ["ingress"], [f"{RUN}/alive/{robot}/*"]
            ),
            _allow(f"{robot}-read", ["declare_subscriber"], ["ingress"], reads),
            _allow(f"{robot}-receive", ["put"], ["egress"], reads),
        ]
        policies.append(
            {
                "id": robot,
                "subjects": [robot],
                "rules": [
                    "interest",
                    "see-presence",
                    "hear-presence",
                    *(f"{robot}-{r}" for r in ("publish", "present", "read", "receive")),
                ],
            }
        )
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }


def init_credentials(
    directory: Path, *, robots: int, router_hosts: tuple[str, ...] = ()
) -> list[str]:
    """Write ca.pem/ca.key, <id>.pem/<id>.key per process, acl.json5 and manifest.json; returns
    the ids. Refuses to overwrite an existing CA (it would orphan the certificates out there)."""
    robot_names = robot_ids(robots)
    ids = [ROUTER_ID, WORLD_ID, DASHBOARD_ID, LAUNCHER_ID, *robot_names]
    manifest = {"robots": robots}
    write_credentials(directory, ids, access_control(robot_names), router_hosts, manifest)
    return ids


def write_credentials(
    directory: Path,
    ids: list[str],
    acl: dict[str, Any],
    router_hosts: tuple[str, ...],
    manifest: dict[str, Any],
) -> None:
    """A CA, a certificate per id (the router's valid for its hosts), the access control and
    the manifest."""
    directory.mkdir(parents=True, exist_ok=True)
    if (directory / "ca.pem").exists():
        raise ValueError(f"{directory}: already holds a CA (ca.pem); use a new folder")
    ca_key = _key()
    ca = _certificate("talkbots CA", ca_key)
    _write_key(directory / "ca.key", ca_key)
    _write_certificate(directory / "ca.pem", ca)
    hosts = ("localhost", "127.0.0.1", *router_hosts)
    for identity in ids:
        key = _key()
        leaf = _certificate(
            identity,
            key,
            issuer=ca.subject,
            signer=ca_key,
            hosts=hosts if identity == ROUTER_ID else (),
        )
        _write_key(directory / f"{identity}.key", key)
        _write_certificate(directory / f"{identity}.pem", leaf)
    (directory / ACL_FILE).write_text(json.dumps(acl, indent=1) + "\n", encoding="utf-8")
    manifest = {"ids": ids, **manifest, "router_hosts": list(hosts)}
    (directory / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
