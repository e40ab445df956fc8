"""Table of malformed action-set files (issue 2, point 2), shared by the API and CLI tests.

Each entry: (id, file content as bytes or None for "no file", needle the message must contain).
The message must also name the file; the needle names the offending entry or the problem.
"""

from __future__ import annotations

BAD_FILES: list[tuple[str, bytes | None, str]] = [
    ("nan-literal", b'{"actions": [[0, 0], [NaN, 1]]}', "NaN"),
    ("infinity-literal", b'{"actions": [[0, 0], [1, -Infinity]]}', "Infinity"),
    ("nan-string", b'{"actions": [[0, 0], ["nan", 1]]}', "actions[1][0]"),
    ("inf-string", b'{"actions": [[0, 0], [1, "inf"]]}', "actions[1][1]"),
    ("ragged", b'{"actions": [[0, 0], [1]]}', "actions[1]"),
    ("ragged-longer", b'{"actions": [[0, 0], [1, 2], [1, 2, 3]]}', "actions[2]"),
    ("no-zero", b'{"actions": [[1, 0], [0, 1]]}', "zero action"),
    ("near-zero-is-not-zero", b'{"actions": [[1e-70, 0], [0, 1]]}', "zero action"),
    ("tiny-magnitude", b'{"actions": [[0, 0], [1e-300, 0], [0, 1]]}', "magnitude"),
    ("empty-set", b'{"actions": []}', "empty"),
    ("zero-dimension", b'{"actions": [[]]}', "dimension"),
    ("unparsable-string", b'{"actions": [[0, 0], ["1/", 1]]}', "actions[1][0]"),
    ("unknown-function", b'{"actions": [[0, 0], ["foo(2)", 1]]}', "actions[1][0]"),
    ("non-constant", b'{"actions": [[0, 0], ["x + 1", 1]]}', "actions[1][0]"),
    ("non-real", b'{"actions": [[0, 0], ["sqrt(-1)", 1]]}', "not real"),
    ("division-by-zero", b'{"actions": [[0, 0], ["1/0", 1]]}', "actions[1][0]"),
    ("empty-string", b'{"actions": [[0, 0], ["", 1]]}', "actions[1][0]"),
    ("boolean", b'{"actions": [[0, 0], [true, 1]]}', "actions[1][0]"),
    ("null", b'{"actions": [[0, 0], [1, null]]}', "actions[1][1]"),
    ("object-coordinate", b'{"actions": [[0, 0], [{"x": 1}, 1]]}', "actions[1][0]"),
    ("nested-list-coordinate", b'{"actions": [[0, 0], [[1], 1]]}', "actions[1][0]"),
    ("point-not-a-list", b'{"actions": [[0, 0], 5]}', "actions[1]"),
    ("actions-not-a-list", b'{"actions": "0,0"}', "actions"),
    ("actions-object", b'{"actions": {"a": [0, 0]}}', "actions"),
    ("missing-actions", b'{"name": "x"}', "actions"),
    ("top-level-list", b'[[0, 0], [1, 0]]', "object"),
    ("name-not-string", b'{"name": 5, "actions": [[0]]}', "name"),
    ("not-json", b'{"actions": [[0, 0], [1, 0]', "JSON"),
    ("not-json-text", b"actions: [[0, 0]]", "JSON"),
    ("empty-file", b"", "JSON"),
    ("not-utf8", b"\xff\xfe\x00{", "UTF-8"),
    ("missing-file", None, "no such file"),
]
