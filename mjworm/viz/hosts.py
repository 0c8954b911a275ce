"""The viewer's listening host, checked as text (without MuJoCo Studio, for the command line)."""

from __future__ import annotations

from mjworm.errors import ParameterError

#: What listens on every network interface, written out (the only way to ask for it).
EVERY_INTERFACE = ("0.0.0.0", "::")


def check_host_text(host: object) -> str:
    """``host`` if it is a non-blank str; a ParameterError on ``host`` if not. An empty host
    means every interface to a socket (as an unset ``$HOST`` in a script would give): the
    viewer, which has no authentication, listens there only when asked with 0.0.0.0 or ::."""
    if not isinstance(host, str):
        raise ParameterError("host", host, "must be a str, e.g. 127.0.0.1")
    if not host.strip():
        raise ParameterError("host", host, "must not be empty or blank (that would listen on "
                             f"every network); write {' or '.join(EVERY_INTERFACE)} for every "
                             "network, 127.0.0.1 for this machine only")
    if host != host.strip():
        raise ParameterError("host", host, "must not start or end with a space")
    return host
