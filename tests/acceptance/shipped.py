"""The shipped stack as the acceptance tests see it: its URL, the printed admin login, a token, its output."""

from __future__ import annotations

import json
import subprocess
import urllib.request
from dataclasses import dataclass, field
from typing import Any


@dataclass
class Stack:
    """The running stack: its workstation URL, the admin's printed login, an admin token and its output."""

    url: str
    process: subprocess.Popen[str]
    lines: list[str] = field(default_factory=list)
    username: str = ""
    password: str = ""
    token: str = ""

    def api(self, path: str, *, raw: bool = False) -> Any:
        """GET ``path`` with the admin's token: the JSON body, or (status, bytes) when ``raw``."""
        req = urllib.request.Request(self.url + path, headers={"Authorization": f"Bearer {self.token}"})
        with urllib.request.urlopen(req, timeout=30) as res:
            body = res.read()
            return (res.status, body) if raw else json.loads(body)
