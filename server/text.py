"""User-supplied text made safe to show: scene names, object ids, instructions, transcripts.

Text reaches viewers in three ways. The console, the visitors' page and the replay set it with
`textContent` (never as HTML), so they need nothing from here. The viser side panel renders
Markdown that may hold HTML (tags, images, links all render), so every user-supplied piece of it
goes through `markdown_text` first: HTML-escaped, then every Markdown punctuation mark escaped, and
line breaks flattened, so that the text shows literally and cannot open a link, an image or a tag.
"""

from __future__ import annotations

import html
import re

_MARKDOWN = re.compile(r"([\\`*_{}\[\]()#+\-.!|~])")  # ">" and "<" are left to html.escape
_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f]")


def markdown_text(text: object, limit: int = 200) -> str:
    """`text` as Markdown that renders to exactly that text (at most `limit` characters, on one line).

    The Markdown punctuation is backslash-escaped (so no emphasis, link `[..](..)`, image `![..]`,
    code span or heading can start), then `html.escape` turns `<`, `>`, `&` and quotes into entities
    (so no tag or attribute can start). Newlines become spaces: one value cannot add lines of its own.
    """
    flat = _CONTROL.sub("", str(text)).replace("\r", " ").replace("\n", " ")
    if len(flat) > limit:
        flat = flat[: limit - 1] + "…"
    return html.escape(_MARKDOWN.sub(r"\\\1", flat), quote=True)
