"""Pages from templates: the Jinja2 environment, the inline assets, writing a page whole.

Every page is one file: the styles, the plotly.js bundle (``PLOTLY_JS``: plotly.js's official
*basic* partial bundle — scatter, bar, pie — shipped in ``static/`` under its MIT licence), the
page's script and its data are inlined, so it opens from ``file://`` with no server and no
network. Templates autoescape every string (scenario names, descriptions, log metadata); the
data go in as ``tojson`` inside a ``<script type="application/json">``, which escapes ``<``,
``>`` and ``&``, so no string can close the script.
"""

from __future__ import annotations

import functools
import os
import tempfile
from pathlib import Path
from typing import Any

import jinja2

from .. import __version__

HERE = Path(__file__).resolve().parent
STATIC = HERE / "static"
PLOTLY_JS = STATIC / "plotly-basic.min.js"
PLOTLY_VERSION = "4.2.0"  # npm plotly.js-basic-dist-min; ``make plotly-js`` fetches it again
PLOTLY_SHA256 = "5766302bf0bfcdfcc6a6534e2668042e18a3d3922dbcd90867303d7554cb4353"


@functools.cache
def environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(HERE / "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    env.policies["json.dumps_kwargs"] = {"sort_keys": False, "separators": (",", ":")}
    return env


@functools.cache
def _asset(name: str) -> str:
    return (STATIC / name).read_text(encoding="utf-8")


def render(template: str, *, data: dict[str, Any] | None = None, **context: Any) -> str:
    """The page ``template`` with ``context``; ``data`` is what the page's script reads."""
    return (
        environment()
        .get_template(template)
        .render(
            css=_asset("report.css"),
            plotly_js=_asset(PLOTLY_JS.name) if data is not None else "",
            report_js=_asset("report.js") if data is not None else "",
            data=data,
            version=__version__,
            **context,
        )
    )


def write_page(path: str | os.PathLike[str], html: str) -> None:
    """Write ``html`` to ``path`` through a temporary file renamed at the end: never half a
    page."""
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".tmp-", suffix=".html")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(html)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
