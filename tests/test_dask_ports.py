"""A LocalCluster started by hydroact never competes for the Dask dashboard's default port.

Parallel test runs (or a user's own cluster) may hold port 8787; distributed then warns
"Port 8787 is already in use", which the test suite turns into an error.
"""

from __future__ import annotations

import contextlib
import socket
import warnings

import pytest

pytest.importorskip("distributed")

from hydroact import __version__
from hydroact.studies import executors


def _version() -> str:
    return __version__


def test_local_cluster_starts_while_port_8787_is_taken(monkeypatch: pytest.MonkeyPatch) -> None:
    # the workers' solver warm-up has nothing to do with ports and takes most of the time
    monkeypatch.setattr(executors, "warm_up", _version)
    with contextlib.ExitStack() as stack:
        holder = stack.enter_context(socket.socket(socket.AF_INET, socket.SOCK_STREAM))
        with contextlib.suppress(OSError):  # already taken by someone else: just as good
            holder.bind(("127.0.0.1", 8787))
            holder.listen(1)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            with executors.DaskExecutor(n_workers=1) as ex:
                assert ex.client is not None
