"""The live view's bridge settings without processes (pm5dof_view.bridge_parameters): each parameter alone at its
bounds, who may set parameters, the TLS files as the bridge reads them and as the server takes them."""
from pathlib import Path

import pytest
import yaml

from pm5dof_graph.params import ConfigError
from pm5dof_loop.graph import load_config
from pm5dof_plant.scenario import run_files

TLS = Path(__file__).resolve().parents[1] / "data" / "tls"  # two self-signed pairs (tests/data/README.md)
# each setting's range: (lowest accepted, highest accepted), and a step past each
BOUNDS = {"port": (1, 65535), "stream_rate": (1.0, 1000.0), "message_backlog": (16, 1_000_000),
          "linger": (0.0, 60.0)}


def bridge_values(tmp_path, values: dict) -> dict:
    path = tmp_path / "bridge.yaml"
    path.write_text(yaml.safe_dump({"/**/bridge": {"ros__parameters": values}}))
    return load_config(run_files("case1", [path]))["bridge"]


@pytest.mark.parametrize("name", sorted(BOUNDS))
def test_each_bridge_setting_is_accepted_at_its_bounds_and_refused_past_them(tmp_path, name):
    low, high = BOUNDS[name]
    for value in (low, high):
        got = bridge_values(tmp_path, {name: value})[name]
        assert got == value and type(got) is type(value), (name, value)
    step = 1 if isinstance(low, int) else 0.5
    with pytest.raises(ConfigError, match=rf"{name}: must be >= {low}, got {low - step}"):
        bridge_values(tmp_path, {name: low - step})
    with pytest.raises(ConfigError, match=rf"{name}: must be <= {high}, got {high + step}"):
        bridge_values(tmp_path, {name: high + step})


def test_a_run_serves_this_machine_alone_read_only_elsewhere_and_without_tls_unless_told(tmp_path):
    """What a run's bridge gets when nothing is said: 127.0.0.1, clients that may not set parameters off it, ws://."""
    from pm5dof_view.bridge_parameters import PARAMETERS, settable, tls_problem

    values = load_config(run_files("case1"))["bridge"]
    assert {param.name for param in PARAMETERS} <= set(values)
    assert values["host"] == "127.0.0.1" and values["allow_set"] is False
    assert (values["tls_cert"], values["tls_key"]) == ("", "") and tls_problem("", "") is None
    assert settable(values["host"], values["allow_set"]) and not settable("0.0.0.0", values["allow_set"])


def test_the_settable_rule_of_the_live_view():
    """Clients may set parameters on a loopback address, elsewhere only when allowed (a name is not known to be
    this machine's alone)."""
    from pm5dof_view.bridge_parameters import settable

    for host in ("127.0.0.1", "127.0.0.2", "::1", "localhost"):
        assert settable(host, False), host
    for host in ("0.0.0.0", "192.168.1.20", "::", "machine.local"):
        assert not settable(host, False) and settable(host, True), host


def pem(tmp_path, name: str, marker: str) -> str:
    path = tmp_path / name
    path.write_text(f"-----BEGIN {marker}-----\nMIIB\n-----END {marker}-----\n")
    return str(path)


def test_the_live_views_tls_files_are_refused_naming_the_file_and_what_is_wrong(tmp_path):
    """Both or neither; each a PEM file of its kind; a key not in PKCS#8 gets the command that converts it."""
    from pm5dof_view.bridge_parameters import tls_material

    cert, key = pem(tmp_path, "cert.pem", "CERTIFICATE"), pem(tmp_path, "key.pem", "PRIVATE KEY")
    assert tls_material("", "") is None
    assert tls_material(cert, key) == (open(cert, "rb").read(), open(key, "rb").read())
    rsa, binary = pem(tmp_path, "rsa.pem", "RSA PRIVATE KEY"), tmp_path / "binary.pem"
    binary.write_bytes(bytes(range(256)))
    for given, message in (((cert, ""), "a certificate was given, no key"),
                           (("", key), "a key was given, no certificate"),
                           ((str(tmp_path / "none.pem"), key), f"TLS certificate {tmp_path / 'none.pem'}: cannot be "
                                                               f"read (No such file or directory)"),
                           ((str(tmp_path), key), f"TLS certificate {tmp_path}: a directory, not a PEM file"),
                           ((key, key), f"TLS certificate {key}: not a PEM certificate"),
                           ((str(binary), key), f"TLS certificate {binary}: not a PEM certificate"),
                           ((cert, cert), f"TLS key {cert}: not a PEM private key"),
                           ((cert, rsa), f"TLS key {rsa}: not an unencrypted PKCS#8 key, which the view takes; "
                                         f"convert it with: openssl pkcs8 -topk8 -nocrypt -in {rsa}")):
        with pytest.raises(ValueError) as error:
            tls_material(*given)
        assert message in str(error.value), given


def test_a_certificate_and_its_key_serve_and_a_key_of_another_is_refused_by_the_server():
    """The pair as the server takes it (foxglove-sdk's own check, in this process on a free loopback port): a
    certificate with its key serves; with another certificate's key it is refused, naming both files."""
    from pm5dof_view.bridge_parameters import tls_problem

    cert, key, other = TLS / "cert.pem", TLS / "key.pem", TLS / "key2.pem"
    assert tls_problem(str(cert), str(key)) is None
    assert tls_problem(str(TLS / "cert2.pem"), str(other)) is None
    problem = tls_problem(str(cert), str(other))
    assert problem.startswith(f"TLS certificate {cert} and key {other} cannot serve (") and "KeyMismatch" in problem
    assert problem.endswith("are they a certificate and its key?")
    assert tls_problem(str(cert), "") == ("the live view's TLS needs a certificate and its key: a certificate was "
                                          "given, no key (--view-tls-cert FILE --view-tls-key FILE)")


def test_the_pair_is_checked_on_a_free_port_of_its_own():
    """The server the check starts takes a free port, whatever else listens: with port 1 taken (where this account
    may bind it; elsewhere no check could), a good pair still passes."""
    import socket

    from pm5dof_view.bridge_parameters import tls_problem

    with socket.socket() as low:
        try:
            low.bind(("127.0.0.1", 1))
            low.listen()
        except OSError:  # not root: port 1 is this account's no more than the check's
            pass
        assert tls_problem(str(TLS / "cert.pem"), str(TLS / "key.pem")) is None
