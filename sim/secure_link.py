"""``python -m sim.secure_link``: certificates and Zenoh configurations for an authenticated, authorised fleet link.

    python -m sim.secure_link --vehicles 1-10 --router 192.168.1.10 --out secure/

Everything is Zenoh's own (docs/fleet.md §3, "A secure link"): TLS with mutual authentication, one certificate per
process (common name ``sim-N`` or ``autopilot-N``) signed by the fleet's own CA, and the router's access control
keyed on those common names, default deny. Vehicle N's simulator may publish only ``vehicle/N/sensors/**``, its
status and its liveliness token; vehicle N's autopilot only ``vehicle/N/actuators/**``, ``controller/**``,
``failures``, its status and its token; each may subscribe to vehicle N's keys and nothing else. A session
without a certificate of this CA is refused at connect. ``--users`` adds user-password authentication
(``transport.auth.usrpwd``, one user per process) on top, with the same rules keyed on the user names.

The certificates are made with the ``openssl`` command (P-256 keys, the CA's key stays in ``--out``). Written:
``ca.pem``/``ca.key``, ``router.pem``/``.key`` (subject alternative names: ``--router`` and 127.0.0.1),
``sim-N.*`` and ``autopilot-N.*``, ``router.json5``, ``sim-N.json5`` and ``autopilot-N.json5`` (clients of the
router, the loopback defaults' 1 s lease), and ``users.txt`` with ``--users``.
"""

from __future__ import annotations

import argparse
import ipaddress
import json
import secrets
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from autopilot.common.simlink import keys
from autopilot.common.simlink.transport import LEASE_MS

ROLES = ("sim", "autopilot")
DAYS = 825  # the longest validity TLS clients commonly accept for a leaf certificate


def subject(role: str, vehicle_id: int) -> str:
    """The common name (and user name) of vehicle ``vehicle_id``'s simulator or autopilot."""
    return f"{role}-{keys.check_vehicle_id(vehicle_id)}"


def writes(role: str, vehicle_id: int) -> list[str]:
    """The keys only this process may publish (or declare a liveliness token on)."""
    k = lambda name: keys.key(vehicle_id, name)  # noqa: E731
    if role == "sim":
        return [keys.sensors_wildcard(vehicle_id), k(keys.STATUS_SIM), k(keys.ALIVE_SIM)]
    return [k("actuators/**"), k("controller/**"), k(keys.FAILURES), k(keys.STATUS_AUTOPILOT), k(keys.ALIVE_AUTOPILOT)]


def access_control(vehicle_ids: list[int], by: str = "cert_common_names") -> dict[str, Any]:
    """The router's ``access_control`` block: default deny, each process the rights of its role on its vehicle.

    ``by`` is the subject's attribute (``cert_common_names`` with TLS, ``usernames`` with user-password). Zenoh
    checks ingress (what a client sends the router) and egress (what the router sends it) separately: writes are
    ingress puts, reads egress puts, and subscriptions declarations in both directions (the router forwards them,
    which is how a publisher learns it has a subscriber)."""
    rules: list[dict[str, Any]] = []
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    for n in vehicle_ids:
        own = f"vehicle/{n}/**"
        rules += [
            {
                "id": f"v{n}-reads",
                "permission": "allow",
                "flows": ["egress"],
                "messages": ["put", "delete", "liveliness_token"],
                "key_exprs": [own],
            },
            {
                "id": f"v{n}-declares",
                "permission": "allow",
                "flows": ["ingress", "egress"],
                "messages": ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"],
                "key_exprs": [own],
            },
        ]
        for role in ROLES:
            name = subject(role, n)
            rules.append(
                {
                    "id": f"{name}-writes",
                    "permission": "allow",
                    "flows": ["ingress"],
                    "messages": ["put", "delete", "liveliness_token"],
                    "key_exprs": writes(role, n),
                }
            )
            subjects.append({"id": name, by: [name]})
            policies.append({"rules": [f"{name}-writes", f"v{n}-reads", f"v{n}-declares"], "subjects": [name]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}


def _transport(tls: dict[str, Any], user: tuple[str, str] | None, dictionary: Path | None) -> dict[str, Any]:
    t: dict[str, Any] = {"link": {"tx": {"lease": LEASE_MS, "keep_alive": 4}, "tls": tls}}
    if user is not None or dictionary is not None:
        usrpwd: dict[str, Any] = {}
        if user is not None:
            usrpwd |= {"user": user[0], "password": user[1]}
        if dictionary is not None:
            usrpwd["dictionary_file"] = str(dictionary)
        t["auth"] = {"usrpwd": usrpwd}
    return t


def router_config(out: Path, listen: str, vehicle_ids: list[int], users: bool = False) -> dict[str, Any]:
    d = out.resolve()
    tls = {
        "root_ca_certificate": str(d / "ca.pem"),
        "enable_mtls": True,
        "listen_private_key": str(d / "router.key"),
        "listen_certificate": str(d / "router.pem"),
    }
    return {
        "mode": "router",
        "listen": {"endpoints": [listen]},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
        "transport": _transport(tls, None, d / "users.txt" if users else None),
        "access_control": access_control(vehicle_ids, "usernames" if users else "cert_common_names"),
    }


def client_config(out: Path, name: str, router: str, password: str | None = None) -> dict[str, Any]:
    d = out.resolve()
    tls = {
        "root_ca_certificate": str(d / "ca.pem"),
        "enable_mtls": True,
        "connect_private_key": str(d / f"{name}.key"),
        "connect_certificate": str(d / f"{name}.pem"),
    }
    t = _transport(tls, (name, password) if password is not None else None, None)
    t["unicast"] = {"open_timeout": LEASE_MS, "accept_timeout": LEASE_MS}
    return {
        "mode": "client",
        "connect": {"endpoints": [router]},
        "listen": {"endpoints": []},
        "scouting": {"multicast": {"enabled": False}},
        "transport": t,
    }


# Every key a new P-256 EC key, unencrypted (the processes read it at start-up).
_NEW_KEY = ("-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes")


def _openssl(*args: str) -> None:
    r = subprocess.run(["openssl", *args], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"openssl {args[0]} failed: {r.stderr.strip()}")


def make_ca(out: Path, name: str = "ca", cn: str = "sitl-fleet-ca") -> None:
    _openssl(
        "req",
        "-x509",
        *_NEW_KEY,
        "-days",
        str(DAYS),
        "-keyout",
        str(out / f"{name}.key"),
        "-out",
        str(out / f"{name}.pem"),
        "-subj",
        f"/CN={cn}",
        "-addext",
        "basicConstraints=critical,CA:TRUE",
        "-addext",
        "keyUsage=critical,keyCertSign,cRLSign",
    )


def make_certificate(out: Path, name: str, hosts: Sequence[str] = (), ca: str = "ca") -> None:
    """``name.key`` and ``name.pem`` (common name ``name``), signed by ``ca``; ``hosts`` (IP addresses or DNS
    names) are the subject alternative names a client checks when it connects to this one (the router)."""
    sans = []
    for h in [*hosts] or [name]:
        try:
            ipaddress.ip_address(h)
            sans.append(f"IP:{h}")
        except ValueError:
            sans.append(f"DNS:{h}")
    ext = out / f"{name}.ext"
    ext.write_text(
        "basicConstraints=CA:FALSE\nkeyUsage=critical,digitalSignature\n"
        f"extendedKeyUsage=serverAuth,clientAuth\nsubjectAltName={','.join(sans)}\n"
    )
    csr = out / f"{name}.csr"
    _openssl(
        "req",
        *_NEW_KEY,
        "-keyout",
        str(out / f"{name}.key"),
        "-out",
        str(csr),
        "-subj",
        f"/CN={name}",
    )
    _openssl(
        "x509",
        "-req",
        "-in",
        str(csr),
        "-CA",
        str(out / f"{ca}.pem"),
        "-CAkey",
        str(out / f"{ca}.key"),
        "-CAcreateserial",
        "-days",
        str(DAYS),
        "-out",
        str(out / f"{name}.pem"),
        "-extfile",
        str(ext),
    )
    csr.unlink()
    ext.unlink()
    (out / f"{name}.key").chmod(0o600)


def write_setup(
    out: Path,
    vehicle_ids: list[int],
    router_host: str = "127.0.0.1",
    port: int = 7447,
    listen: str | None = None,
    users: bool = False,
) -> dict[str, Path]:
    """The CA, every certificate and every configuration of the fleet in ``out``; returns the configurations by
    name (``router``, ``sim-1``, ``autopilot-1``, ...)."""
    out.mkdir(parents=True, exist_ok=True)
    make_ca(out)
    make_certificate(out, "router", sorted({router_host, "127.0.0.1"}))
    endpoint = f"tls/{router_host}:{port}"
    written = {"router": out / "router.json5"}
    passwords: dict[str, str] = {}
    for n in vehicle_ids:
        for role in ROLES:
            name = subject(role, n)
            make_certificate(out, name)
            passwords[name] = secrets.token_urlsafe(18)
            cfg = client_config(out, name, endpoint, passwords[name] if users else None)
            written[name] = out / f"{name}.json5"
            written[name].write_text(json.dumps(cfg, indent=2) + "\n")
    if users:
        (out / "users.txt").write_text("".join(f"{u}:{p}\n" for u, p in passwords.items()))
        (out / "users.txt").chmod(0o600)
    router = router_config(out, listen or f"tls/0.0.0.0:{port}", vehicle_ids, users)
    written["router"].write_text(json.dumps(router, indent=2) + "\n")
    for p in written.values():
        if p.name != "router.json5" or users:
            p.chmod(0o600)  # a client's file holds its password with --users
    return written


def vehicle_ids(text: str) -> list[int]:
    """``1-3,7`` → [1, 2, 3, 7]."""
    ids: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        ids += range(int(a), int(b or a) + 1)
    return [keys.check_vehicle_id(i) for i in ids]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m sim.secure_link", description=__doc__.split("\n\n")[2].replace("\n", " ")
    )
    p.add_argument("--vehicles", type=vehicle_ids, default=[1], help="vehicle ids, e.g. 1-10 or 1,3 (default 1)")
    p.add_argument(
        "--router",
        default="127.0.0.1",
        metavar="HOST",
        help="the router's address as the clients reach it (IP or DNS name; default 127.0.0.1)",
    )
    p.add_argument("--port", type=int, default=7447, help="the router's TLS port (default 7447)")
    p.add_argument("--listen", help="the router's listen endpoint (default tls/0.0.0.0:PORT)")
    p.add_argument("--users", action="store_true", help="user-password authentication as well (users.txt)")
    p.add_argument("--out", type=Path, required=True, help="directory to write into")
    args = p.parse_args(argv)
    try:
        written = write_setup(args.out, args.vehicles, args.router, args.port, args.listen, args.users)
    except (RuntimeError, OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for name, path in written.items():
        print(f"{name:14s} {path}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
