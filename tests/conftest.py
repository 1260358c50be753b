"""Suite-wide test setup: the analysis cache and its signing key live in a private temporary
folder, so no test reads or writes the user's real cache or config folders."""

from __future__ import annotations

import os
import tempfile

_ROOT = tempfile.mkdtemp(prefix="hsea-tests-")
os.environ.setdefault("XDG_CONFIG_HOME", os.path.join(_ROOT, "config"))
os.environ.setdefault("XDG_CACHE_HOME", os.path.join(_ROOT, "cache"))
