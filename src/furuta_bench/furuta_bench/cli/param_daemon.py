"""The parameter daemon of `furuta param`: one DDS participant kept alive between commands.

A `furuta param get` from a fresh process pays for importing rclpy, a new DDS participant and
the discovery of the graph before its one service round trip: 2.4-6 s here. ros2cli answers
this with a daemon; so does furuta. The first `furuta param` starts
``python -m furuta_bench.cli.param_daemon SOCKET`` detached from the terminal; it holds one rclpy
node and its service clients, and answers JSON requests on a Unix socket (mode 0600) until it
has been idle for ``FURUTA_PARAM_DAEMON_IDLE_S`` seconds (600 by default). One daemon per graph:
the socket's name is keyed on the environment that decides what a participant sees
(ROS_DOMAIN_ID, discovery range, static peers, RMW) and on the Python environment (sys.prefix).
A lock file makes a second daemon for the same key step aside. Whatever goes wrong on the way
(no daemon comes up, it dies mid-call), :func:`ask` returns None and `furuta param` asks from
its own process.
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import hashlib
import json
import os
import pathlib
import socket
import subprocess
import sys
import time

#: what decides which graph a participant sees: one daemon per combination
GRAPH_ENV = ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_STATIC_PEERS',
             'ROS_LOCALHOST_ONLY', 'RMW_IMPLEMENTATION', 'FASTRTPS_DEFAULT_PROFILES_FILE')
#: bumped when requests or answers change, so an old daemon is never asked a new question
PROTOCOL = 1
IDLE_ENV = 'FURUTA_PARAM_DAEMON_IDLE_S'
DEFAULT_IDLE_S = 600.0
#: a daemon's start (rclpy's import, the participant) on a loaded 2-core machine
START_WAIT_S = 20.0


def socket_path(env: dict[str, str] | os._Environ = os.environ) -> pathlib.Path:
    """The daemon's socket for the graph ``env`` describes."""
    key = '\0'.join([f'protocol={PROTOCOL}', sys.prefix,
                     *(f'{name}={env.get(name, "")}' for name in GRAPH_ENV)])
    digest = hashlib.sha256(key.encode()).hexdigest()[:16]
    return pathlib.Path(env.get('XDG_RUNTIME_DIR') or '/tmp') / f'furuta-param-{os.getuid()}-{digest}.sock'


def _exchange(path: pathlib.Path, request: dict, timeout_s: float) -> dict:
    """Send one request, read the whole answer (the daemon closes after it)."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as conn:
        conn.settimeout(timeout_s)
        conn.connect(str(path))
        conn.sendall(json.dumps(request).encode())
        conn.shutdown(socket.SHUT_WR)
        return json.loads(_read_to_end(conn))


def _read_to_end(conn: socket.socket) -> bytes:
    chunks = []
    while chunk := conn.recv(65536):
        chunks.append(chunk)
    return b''.join(chunks)


def _start(path: pathlib.Path) -> bool:
    """Start a daemon for ``path`` and wait until it accepts; False if none came up in time."""
    idle_s = os.environ.get(IDLE_ENV, str(DEFAULT_IDLE_S))
    try:
        with open(path.with_suffix('.log'), 'ab') as log:
            subprocess.Popen([sys.executable, '-m', 'furuta_bench.cli.param_daemon', str(path),
                              '--idle-s', idle_s], stdin=subprocess.DEVNULL, stdout=log,
                             stderr=subprocess.STDOUT, start_new_session=True)
    except OSError:  # no place for its socket and log: the caller asks itself
        return False
    deadline = time.monotonic() + START_WAIT_S
    while time.monotonic() < deadline:
        with contextlib.suppress(OSError), socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as probe:
            probe.connect(str(path))
            return True
        time.sleep(0.05)
    return False


def ask(verb: str, node: str, name: str | None, value: str | None,
        timeout: float) -> tuple[int, str, str] | None:
    """(exit code, stdout, stderr) of the verb, answered by the daemon; None if it cannot be."""
    path = socket_path()
    request = {'verb': verb, 'node': node, 'name': name, 'value': value, 'timeout': timeout}
    for attempt in range(2):
        try:
            code, out, err = _exchange(path, request, timeout + START_WAIT_S)['answer']
            return int(code), str(out), str(err)
        except (FileNotFoundError, ConnectionRefusedError):
            if attempt or not _start(path):
                return None
        except (OSError, ValueError, KeyError, TypeError):
            return None  # died or garbled mid-call: the caller asks itself (get and set repeat safely)
    return None


def stop(path: pathlib.Path) -> bool:
    """Ask the daemon at ``path`` to exit; True if one was there and said it would."""
    try:
        return _exchange(path, {'stop': True}, 10.0).get('stopping') is True
    except (OSError, ValueError):
        return False


def _take_lock(path: pathlib.Path, wait_s: float = 2.0):
    """The daemon's lock file, held for its life; None when another daemon holds it."""
    lock = open(str(path) + '.lock', 'w')
    deadline = time.monotonic() + wait_s  # a daemon that is just exiting lets go soon
    while True:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return lock
        except BlockingIOError:
            if time.monotonic() > deadline:
                lock.close()
                return None
            time.sleep(0.1)


def serve(path: pathlib.Path, idle_s: float) -> int:
    """Answer requests on ``path`` until idle for ``idle_s``, SIGINT/SIGTERM or a stop request."""
    lock = _take_lock(path)
    if lock is None:
        return 0  # another daemon serves this graph
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from furuta_bench.cli.param_calls import ServiceCalls, execute
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('furuta_param_daemon')
    calls = ServiceCalls(node)
    path.unlink(missing_ok=True)  # a dead daemon's socket: we hold the lock, so it is no one's
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    umask = os.umask(0o177)
    try:
        server.bind(str(path))
    finally:
        os.umask(umask)
    server.listen(16)
    server.settimeout(1.0)
    last, stopping = time.monotonic(), False
    try:
        while not stopping and time.monotonic() - last < idle_s:
            try:
                conn, _ = server.accept()
            except TimeoutError:
                continue
            with conn:
                conn.settimeout(30.0)
                try:
                    request = json.loads(_read_to_end(conn))
                    if request.get('stop'):
                        stopping, reply = True, {'stopping': True}
                    else:
                        reply = {'answer': execute(calls, request['verb'], request['node'],
                                                   request.get('name'), request.get('value'),
                                                   float(request['timeout']))}
                except (ValueError, KeyError, TypeError, AttributeError) as exc:
                    reply = {'answer': (2, '', f'furuta param daemon: bad request: {exc!r}\n')}
                except Exception as exc:  # noqa: BLE001 -- one call's failure; keep serving
                    reply = {'answer': (1, '', f'furuta param daemon: {type(exc).__name__}: {exc}\n')}
                with contextlib.suppress(OSError):
                    conn.sendall(json.dumps(reply).encode())
            last = time.monotonic()
    except KeyboardInterrupt:
        pass
    finally:
        path.unlink(missing_ok=True)
        server.close()
        node.destroy_node()
        rclpy.try_shutdown()
        lock.close()
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m furuta_bench.cli.param_daemon SOCKET [--idle-s S]``."""
    parser = argparse.ArgumentParser(prog='furuta_param_daemon', description=__doc__)
    parser.add_argument('socket', type=pathlib.Path)
    parser.add_argument('--idle-s', type=float, default=DEFAULT_IDLE_S)
    args = parser.parse_args(argv)
    if not args.idle_s > 0:
        parser.error(f'--idle-s = {args.idle_s!r}: must be > 0')
    import signal
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # SIGTERM cleans up as SIGINT does
    return serve(args.socket, args.idle_s)


if __name__ == '__main__':
    sys.exit(main())
