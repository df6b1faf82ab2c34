"""Security headers on every response (pages, API, static files, errors, the 413 and 500
replies), checked without a browser; and the templates and scripts hold nothing that the
strict policy would block (no inline script code, no inline event handlers)."""

from __future__ import annotations

import re
from html.parser import HTMLParser
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from httpx import Response

from backend.api.app import create_app
from backend.api.pages import FRONTEND
from backend.api.security import DOCS_CDN
from backend.settings import Settings
from tests.security.crashes import crash_reply

PATHS = ("/", "/health", "/openapi.json", "/study/demo", "/study/no-such-study", "/play",
         "/api/v1/studies/demo", "/api/v1/studies/nope", "/api/v1/me", "/api/v1/rounds/1",
         "/static/css/app.css", "/static/js/game.js", "/static/js/missing.js",
         "/admin", "/admin/login", "/resume/some-token", "/no/such/route")


def directives(policy: str) -> dict[str, list[str]]:
    parsed: dict[str, list[str]] = {}
    for part in policy.split(";"):
        words = part.split()
        if words:
            assert words[0] not in parsed, f"directive {words[0]} given twice"
            parsed[words[0]] = words[1:]
    return parsed


def assert_strict(reply: Response) -> None:
    where = f"{reply.request.method} {reply.request.url.path} ({reply.status_code})"
    for name in ("content-security-policy", "x-content-type-options", "x-frame-options",
                 "referrer-policy"):
        assert len(reply.headers.get_list(name)) == 1, f"{where}: {name} missing or repeated"
    csp = directives(reply.headers["content-security-policy"])
    assert csp["script-src"] == ["'self'"], where
    assert csp["default-src"] == ["'self'"], where
    assert csp["frame-ancestors"] == ["'none'"], where
    assert csp["object-src"] == ["'none'"], where
    assert not any("unsafe" in v for key, vs in csp.items() if key != "style-src"
                   for v in vs), where
    assert reply.headers["x-content-type-options"] == "nosniff", where
    assert reply.headers["x-frame-options"] == "DENY", where
    assert reply.headers["referrer-policy"] in ("same-origin", "no-referrer",
                                                "strict-origin-when-cross-origin"), where


def test_every_kind_of_response_carries_the_strict_headers(client: TestClient) -> None:
    for path in PATHS:
        assert_strict(client.get(path, follow_redirects=False))
    assert_strict(client.post("/api/v1/studies/demo/participants", json={"recruitment": 5}))
    assert_strict(client.request("DELETE", "/api/v1/me"))  # 405
    entered = client.post("/api/v1/studies/demo/participants", json={"recruitment": {}})
    assert entered.status_code == 201
    assert_strict(entered)
    assert_strict(client.get("/play"))  # the consent page, with the session cookie
    assert_strict(client.get("/api/v1/me"))
    assert_strict(client.post("/api/v1/studies/demo/participants",
                              content=b"{}" + b" " * (65 * 1024)))  # 413
    assert_strict(client.get("/static/css/app.css", headers={"range": "bytes=0-10"}))


def test_a_crash_reply_carries_them_too_and_reveals_nothing(settings: Settings) -> None:
    reply = crash_reply(create_app(settings), "secret internals")
    assert reply.json()["error"] == "internal_error"
    assert_strict(reply)


def test_admin_pages_keep_their_own_headers_without_duplicates(client: TestClient) -> None:
    reply = client.get("/admin/login")
    assert reply.headers["cache-control"] == "no-store"
    assert reply.headers.get_list("x-frame-options") == ["DENY"]
    assert_strict(reply)


class Assets(HTMLParser):
    """The off-site things a page loads, each with the CSP directive that must allow it."""

    def __init__(self) -> None:
        super().__init__()
        self.sources: list[tuple[str, str]] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        values = dict(attrs)
        if tag == "script" and (values.get("src") or "").startswith("http"):
            self.sources.append(("script-src", str(values["src"])))
        if tag == "link" and (values.get("href") or "").startswith("http"):
            kind = "img-src" if "icon" in (values.get("rel") or "") else "style-src"
            self.sources.append((kind, str(values["href"])))


@pytest.mark.parametrize("path", ["/docs", "/redoc"])
def test_the_api_docs_get_a_policy_that_lets_them_load(client: TestClient, path: str) -> None:
    reply = client.get(path)
    assert reply.status_code == 200
    csp = directives(reply.headers["content-security-policy"])
    assert csp["frame-ancestors"] == ["'none'"]
    assert reply.headers["x-content-type-options"] == "nosniff"
    assets = Assets()
    assets.feed(reply.text)
    assert assets.sources, "the docs page should load its code from the CDN"
    for directive, source in assets.sources:  # if FastAPI moves its CDN, this says so
        assert any(source.startswith(origin) for origin in csp[directive]
                   if origin.startswith("https://")), (directive, source)
    assert DOCS_CDN in csp["script-src"]
    # the looser policy is for these pages only
    assert_strict(client.get(path + "/x"))


# --- what the strict policy would block ---------------------------------------------------
class InlineCode(HTMLParser):
    """Inline script code and inline event handlers, with their line numbers."""

    def __init__(self) -> None:
        super().__init__()
        self.problems: list[str] = []
        self._inline_script_at: int | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        line = self.getpos()[0]
        for name, value in attrs:
            if name.startswith("on"):
                self.problems.append(f"line {line}: inline event handler {name}=")
            if name in ("href", "src", "action", "formaction") and value and \
                    value.strip().lower().startswith("javascript:"):
                self.problems.append(f"line {line}: javascript: URL in {name}")
        if tag == "script":
            kinds = dict(attrs)
            if not kinds.get("src") and kinds.get("type") != "application/json":
                self._inline_script_at = line

    def handle_endtag(self, tag: str) -> None:
        self._inline_script_at = None

    def handle_data(self, data: str) -> None:
        if self._inline_script_at is not None and data.strip():
            self.problems.append(f"line {self._inline_script_at}: inline <script> code")


def inline_code(html: str) -> list[str]:
    parser = InlineCode()
    parser.feed(html)
    return parser.problems


TEMPLATES = sorted((FRONTEND / "templates").rglob("*.html"))
SCRIPTS = sorted((FRONTEND / "static" / "js").rglob("*.js"))


def test_the_scanner_finds_what_it_should() -> None:
    assert inline_code('<script>alert(1)</script>') == ["line 1: inline <script> code"]
    assert inline_code('<script type="module">\n import "x";</script>') != []
    assert inline_code('<button onclick="go()">x</button>') == [
        "line 1: inline event handler onclick="]
    assert inline_code('<a href="javascript:go()">x</a>') != []
    assert inline_code('<script type="application/json" id="d">{"a": 1}</script>'
                       '<script type="module" src="/static/js/x.js"></script>') == []


@pytest.mark.parametrize("template", TEMPLATES, ids=lambda p: str(p.relative_to(FRONTEND)))
def test_no_template_has_inline_script_or_handlers(template: Path) -> None:
    assert TEMPLATES, "no templates found"
    problems = inline_code(template.read_text(encoding="utf-8"))
    assert not problems, f"{template.name}: {problems} (move the code to /static/js)"


# strings a script could use to run code the policy blocks (eval, string timers) or to write
# markup with handlers into the page
BLOCKED_IN_JS = re.compile(r"\beval\s*\(|\bnew\s+Function\b|set(?:Timeout|Interval)\s*\(\s*[\"'`]"
                           r"|<[a-z][^>]*\son[a-z]+\s*=|setAttribute\(\s*[\"']on|javascript:",
                           re.IGNORECASE)


def test_the_js_pattern_catches_what_it_should() -> None:
    for bad in ('eval("x")', "new Function('x')", 'setTimeout("go()", 1)',
                "el.innerHTML = '<img src=x onerror=go()>'", 'el.setAttribute("onclick", s)'):
        assert BLOCKED_IN_JS.search(bad), bad
    assert not BLOCKED_IN_JS.search("button.addEventListener('click', go); setTimeout(go, 5)")


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: str(p.relative_to(FRONTEND)))
def test_no_script_runs_code_from_strings_or_writes_handlers(script: Path) -> None:
    assert SCRIPTS, "no scripts found"
    for number, line in enumerate(script.read_text(encoding="utf-8").splitlines(), start=1):
        assert not BLOCKED_IN_JS.search(line), f"{script.name}:{number}: {line.strip()}"
