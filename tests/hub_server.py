"""A tiny Hub-compatible HTTP server on 127.0.0.1 for offline tests of the real huggingface_hub client.

It answers the requests that ``create_repo``, ``upload_folder`` / ``create_commit`` and
``snapshot_download`` / ``hf_hub_download`` make (read from huggingface_hub's ``hf_api.py``,
``_commit_api.py``, ``_snapshot_download.py`` and ``file_download.py``):

* ``POST /api/validate-yaml``: the README front matter, parsed with huggingface_hub's ``ModelCard``;
* ``GET /api/agent-harnesses``: the client's agent detection (an empty registry);
* ``POST /api/repos/create`` (409 when the repository exists, which ``exist_ok=True`` accepts);
* ``POST /api/models/{repo}/preupload/{rev}``: every file is sent inline (``uploadMode: regular``), so
  neither LFS nor Xet storage is needed;
* ``POST /api/models/{repo}/commit/{rev}``: the NDJSON commit (base64 file contents);
* ``GET /api/models/{repo}/revision/{rev}`` (repository info, the commit sha) and
  ``GET /api/models/{repo}/tree/{rev}`` (the file listing);
* ``HEAD`` / ``GET /{repo}/resolve/{rev}/{path}`` with ``X-Repo-Commit`` and ``ETag`` headers.

Anything else is answered 404 and recorded in ``HubServer.unknown`` so a test can show what was missed.
"""

from __future__ import annotations

import base64
import hashlib
import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any
from urllib.parse import unquote, urlparse


class Repo:
    def __init__(self, private: bool) -> None:
        self.private = private
        self.files: dict[str, bytes] = {}
        self.sha = "0" * 40
        self.commits = 0

    def commit(self, files: dict[str, bytes], deleted: list[str]) -> str:
        self.files.update(files)
        for path in deleted:
            self.files.pop(path, None)
        self.commits += 1
        digest = hashlib.sha1(
            json.dumps(sorted((k, hashlib.sha1(v).hexdigest()) for k, v in self.files.items())).encode()
        )
        self.sha = digest.hexdigest()
        return self.sha


class HubServer:
    """``with HubServer() as hub: ... hub.endpoint ...``; ``hub.repos[repo_id].files`` holds the uploads."""

    def __init__(self) -> None:
        self.repos: dict[str, Repo] = {}
        self.requests: list[str] = []
        self.unknown: list[str] = []
        self.validated: list[str] = []  # README.md contents that passed /api/validate-yaml
        self._httpd = ThreadingHTTPServer(("127.0.0.1", 0), _handler(self))
        self.endpoint = f"http://127.0.0.1:{self._httpd.server_address[1]}"
        self._thread = threading.Thread(target=self._httpd.serve_forever, daemon=True)

    def __enter__(self) -> HubServer:
        self._thread.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        self._httpd.shutdown()
        self._httpd.server_close()


def _handler(hub: HubServer) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"

        def log_message(self, *args: Any) -> None:  # quiet
            pass

        def _body(self) -> bytes:
            return self.rfile.read(int(self.headers.get("Content-Length") or 0))

        def _send(
            self, status: int, payload: Any = None, headers: dict[str, str] | None = None, head: bool = False
        ) -> None:
            data = (
                payload
                if isinstance(payload, bytes)
                else json.dumps(payload if payload is not None else {}).encode()
            )
            self.send_response(status)
            content_type = "application/octet-stream" if isinstance(payload, bytes) else "application/json"
            self.send_header("Content-Type", content_type)
            self.send_header("Content-Length", str(len(data)))
            for key, value in (headers or {}).items():
                self.send_header(key, value)
            self.end_headers()
            if not head:
                self.wfile.write(data)

        def _not_found(self, what: str, code: str = "RepoNotFound") -> None:
            if code == "RepoNotFound" and "unknown endpoint" in what:
                hub.unknown.append(f"{self.command} {self.path}")
            headers = {"X-Error-Code": code, "X-Error-Message": what}
            self._send(404, {"error": what}, headers, head=self.command == "HEAD")

        def _repo(self, repo_id: str) -> Repo | None:
            return hub.repos.get(repo_id)

        def do_POST(self) -> None:  # noqa: N802
            path = unquote(urlparse(self.path).path)
            hub.requests.append(f"POST {path}")
            body = self._body()
            if path == "/api/validate-yaml":
                return self._validate_yaml(json.loads(body)["content"])
            if path == "/api/repos/create":
                info = json.loads(body)
                repo_id = (
                    f"{info['organization']}/{info['name']}" if info.get("organization") else info["name"]
                )
                if repo_id in hub.repos:
                    return self._send(409, {"error": "You already created this model repo"})
                hub.repos[repo_id] = Repo(info.get("visibility") == "private" or bool(info.get("private")))
                return self._send(200, {"url": f"{hub.endpoint}/{repo_id}", "name": repo_id})
            parts = path.split("/")
            if len(parts) >= 7 and parts[:3] == ["", "api", "models"]:
                repo_id, action = f"{parts[3]}/{parts[4]}", parts[5]
                repo = self._repo(repo_id)
                if repo is None:
                    return self._not_found(f"Repository {repo_id} not found")
                if action == "preupload":
                    files = json.loads(body)["files"]
                    modes = [
                        {"path": f["path"], "uploadMode": "regular", "shouldIgnore": False} for f in files
                    ]
                    return self._send(200, {"files": modes})
                if action == "commit":
                    added: dict[str, bytes] = {}
                    deleted: list[str] = []
                    for line in body.splitlines():
                        item = json.loads(line)
                        if item["key"] == "file":
                            added[item["value"]["path"]] = base64.b64decode(item["value"]["content"])
                        elif item["key"] in ("deletedFile", "deletedFolder"):
                            deleted.append(item["value"]["path"])
                    sha = repo.commit(added, deleted)
                    return self._send(
                        200, {"commitUrl": f"{hub.endpoint}/{repo_id}/commit/{sha}", "commitOid": sha}
                    )
            return self._not_found(f"unknown endpoint {path}")

        def _validate_yaml(self, content: str) -> None:
            """The Hub's README check: the front matter must parse as model-card metadata."""
            from huggingface_hub import ModelCard

            try:
                ModelCard(content, ignore_metadata_errors=False)
            except Exception as err:  # noqa: BLE001 - any parse failure is the client's error
                return self._send(400, {"errors": [{"message": str(err)}], "warnings": []})
            hub.validated.append(content)
            return self._send(200, {"errors": [], "warnings": []})

        def do_GET(self) -> None:  # noqa: N802
            self._get(head=False)

        def do_HEAD(self) -> None:  # noqa: N802
            self._get(head=True)

        def _get(self, head: bool) -> None:
            path = unquote(urlparse(self.path).path)
            hub.requests.append(f"{self.command} {path}")
            parts = path.split("/")
            if path == "/api/agent-harnesses":  # the client's agent detection: an empty registry
                return self._send(200, {"standardEnvVars": [], "harnesses": {}}, head=head)
            if len(parts) >= 6 and parts[:3] == ["", "api", "models"]:
                repo_id, action = f"{parts[3]}/{parts[4]}", parts[5]
                repo = self._repo(repo_id)
                if repo is None:
                    return self._not_found(f"Repository {repo_id} not found")
                if action == "revision":
                    siblings = [{"rfilename": name} for name in sorted(repo.files)]
                    info = {"id": repo_id, "modelId": repo_id, "sha": repo.sha, "private": repo.private}
                    return self._send(200, {**info, "siblings": siblings}, head=head)
                if action == "tree":
                    entries = [
                        {
                            "type": "file",
                            "path": name,
                            "size": len(data),
                            "oid": hashlib.sha1(data).hexdigest(),
                        }
                        for name, data in sorted(repo.files.items())
                    ]
                    return self._send(200, entries, head=head)
            if len(parts) >= 6 and parts[3] == "resolve":
                repo_id, file_path = f"{parts[1]}/{parts[2]}", "/".join(parts[5:])
                repo = self._repo(repo_id)
                if repo is None or file_path not in repo.files:
                    code = "RepoNotFound" if repo is None else "EntryNotFound"
                    return self._not_found(f"{repo_id}: no file {file_path}", code)
                data = repo.files[file_path]
                headers = {"X-Repo-Commit": repo.sha, "ETag": f'"{hashlib.sha1(data).hexdigest()}"'}
                return self._send(200, data, headers, head=head)
            return self._not_found(f"unknown endpoint {path}")

    return Handler
