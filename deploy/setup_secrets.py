"""Generate the secured deployment's secrets: a CA and router certificate, user passwords, client configs.

Run once on the robot host, before ``docker compose -f docker-compose.yml -f deploy/compose.secured.yml up``::

    python deploy/setup_secrets.py                       # writes deploy/secrets/ (git-ignored)
    python deploy/setup_secrets.py --hosts router,robot.lan,192.0.2.10 --force   # other names; replace all

It writes, under ``--out`` (default ``deploy/secrets``):

- ``tls/ca.pem``, ``tls/ca.key``: a new certificate authority (the key never leaves this directory);
- ``tls/router.pem``, ``tls/router.key``: the routers' certificate, valid for every ``--hosts`` name;
- ``users.txt``: the routers' ``user:password`` dictionary, one random password per user; the users are
  the ``usernames`` of the subjects in ``deploy/zenoh/secured/router.json5``;
- ``zenoh/<user>.json5``: each user's Zenoh config, from ``deploy/zenoh/secured/service.json5`` (the
  ``operator-router`` user's from ``operator-router.json5``) with its name and password added.

Paths inside the configs are where the directory is seen by the processes (``--mount-dir``, default
``/etc/mulebot/secrets``, as the compose files mount it). Certificates come from the ``openssl`` command.
Existing secrets are kept unless ``--force`` is given, so that a second run cannot lock services out.
"""

from __future__ import annotations

import argparse
import ipaddress
import json
import secrets
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import zenoh

DEPLOY = Path(__file__).resolve().parent
SECURED = DEPLOY / "zenoh" / "secured"
ROUTER_CONFIG = SECURED / "router.json5"
SERVICE_TEMPLATE = SECURED / "service.json5"
OPERATOR_ROUTER_TEMPLATE = SECURED / "operator-router.json5"
OPERATOR_ROUTER_USER = "operator-router"
DEFAULT_HOSTS = "router,localhost,127.0.0.1"
READABLE = 0o644
"""Mode of the directories, certificates and services' configs: the service containers run as uid 10001."""


def usernames(router_config: Path = ROUTER_CONFIG) -> list[str]:
    """Every username of the access-control subjects of ``router_config``, in file order."""
    subjects = json.loads(zenoh.Config.from_file(str(router_config)).get_json("access_control/subjects"))
    return list(dict.fromkeys(name for subject in subjects for name in subject.get("usernames", [])))


def _openssl(*args: str) -> None:
    openssl = shutil.which("openssl")
    if openssl is None:
        sys.exit("setup_secrets: the openssl command is needed (apt-get install openssl)")
    subprocess.run([openssl, *args], check=True, capture_output=True)


def _san(hosts: list[str]) -> str:
    def entry(host: str) -> str:
        try:
            return f"IP:{ipaddress.ip_address(host)}"
        except ValueError:
            return f"DNS:{host}"

    return ",".join(entry(h) for h in hosts)


def write_tls(tls_dir: Path, hosts: list[str], days: int) -> None:
    """A CA and a router certificate (RSA 2048, SHA-256) valid for ``hosts`` during ``days``."""
    tls_dir.mkdir(parents=True, exist_ok=True)
    ca_key, ca_pem = tls_dir / "ca.key", tls_dir / "ca.pem"
    key, pem = tls_dir / "router.key", tls_dir / "router.pem"
    _openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-sha256", "-days", str(days),
             "-subj", "/CN=mulebot CA", "-keyout", str(ca_key), "-out", str(ca_pem))  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        csr, ext = Path(tmp) / "router.csr", Path(tmp) / "router.ext"
        ext.write_text(
            f"subjectAltName={_san(hosts)}\nbasicConstraints=CA:FALSE\n"
            "keyUsage=digitalSignature,keyEncipherment\nextendedKeyUsage=serverAuth,clientAuth\n"
        )
        _openssl("req", "-newkey", "rsa:2048", "-nodes", "-sha256", "-subj", f"/CN={hosts[0]}",
                 "-keyout", str(key), "-out", str(csr))  # fmt: skip
        _openssl("x509", "-req", "-in", str(csr), "-CA", str(ca_pem), "-CAkey", str(ca_key), "-CAcreateserial",
                 "-CAserial", str(Path(tmp) / "ca.srl"), "-days", str(days), "-sha256", "-extfile", str(ext),
                 "-out", str(pem))  # fmt: skip
    for private in (ca_key, key):
        private.chmod(0o600)
    for public in (ca_pem, pem):
        public.chmod(READABLE)


def client_config(template: Path, user: str, password: str, mount_dir: Path, connect: list[str]) -> str:
    """``template`` with ``user``'s credentials, its secret paths moved under ``mount_dir``, as JSON5 text."""
    conf = zenoh.Config.from_file(str(template))
    conf.insert_json5("transport/auth/usrpwd/user", json.dumps(user))
    conf.insert_json5("transport/auth/usrpwd/password", json.dumps(password))
    if connect:
        conf.insert_json5("connect/endpoints", json.dumps(connect))
    tls = json.loads(conf.get_json("transport/link/tls"))
    for name, value in tls.items():
        if isinstance(value, str) and value.startswith("/etc/mulebot/secrets/"):
            moved = mount_dir / value.removeprefix("/etc/mulebot/secrets/")
            conf.insert_json5(f"transport/link/tls/{name}", json.dumps(str(moved)))
    if conf.get_json("transport/auth/usrpwd/dictionary_file") != "null":
        conf.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(str(mount_dir / "users.txt")))
    header = f"// Generated by deploy/setup_secrets.py from {template.name} for user {user!r}: holds a password.\n"
    return header + str(conf) + "\n"


def write_users(out: Path, mount_dir: Path, connect: list[str]) -> dict[str, str]:
    """A random password per user: ``users.txt`` and ``zenoh/<user>.json5``; returns user -> password."""
    passwords = {user: secrets.token_urlsafe(24) for user in usernames()}
    users_txt = out / "users.txt"
    users_txt.write_text("".join(f"{user}:{password}\n" for user, password in passwords.items()))
    users_txt.chmod(0o600)
    (out / "zenoh").mkdir(exist_ok=True)
    for user, password in passwords.items():
        operator = user == OPERATOR_ROUTER_USER
        template = OPERATOR_ROUTER_TEMPLATE if operator else SERVICE_TEMPLATE
        path = out / "zenoh" / f"{user}.json5"
        path.write_text(client_config(template, user, password, mount_dir, [] if operator else connect))
        path.chmod(0o600 if operator else READABLE)  # zenohd runs as root: only the services need READABLE
    return passwords


def main(argv: list[str] | None = None) -> int:
    """Write every secret under ``--out``; refuse to overwrite existing ones without ``--force``."""
    parser = argparse.ArgumentParser(prog="python deploy/setup_secrets.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=DEPLOY / "secrets", help="output directory (deploy/secrets)")
    parser.add_argument("--hosts", default=DEFAULT_HOSTS, help=f"router certificate names (default: {DEFAULT_HOSTS})")
    parser.add_argument("--mount-dir", type=Path, default=Path("/etc/mulebot/secrets"),
                        help="where the processes see --out (default: /etc/mulebot/secrets)")  # fmt: skip
    parser.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                        help="the services' router endpoint, repeatable (default: the template's)")  # fmt: skip
    parser.add_argument("--days", type=int, default=365, help="certificate validity, days (default: 365)")
    parser.add_argument("--force", action="store_true", help="replace existing secrets")
    args = parser.parse_args(argv)
    if (args.out / "users.txt").exists() and not args.force:
        print(f"setup_secrets: {args.out} already holds secrets; keep them, or pass --force", file=sys.stderr)
        return 1
    args.out.mkdir(parents=True, exist_ok=True)
    write_tls(args.out / "tls", [h.strip() for h in args.hosts.split(",") if h.strip()], args.days)
    users = write_users(args.out, args.mount_dir, args.connect)
    for directory in (args.out, args.out / "tls", args.out / "zenoh"):
        directory.chmod(READABLE | 0o111)
    print(f"setup_secrets: wrote {args.out}: CA, router certificate for {args.hosts}, users {', '.join(users)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
