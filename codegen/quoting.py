"""Text from outside (the paths and file names a user gives) in generated files: one function
per language, each giving text that cannot end, nest or leave the comment it stands in, and
the shell word that the "Regenerate with" line quotes a path with.

Every function first makes the text printable ASCII (`printable`), so that no newline can
start a line of code, no control character reaches a compiler or an XML parser, and a
non-ASCII name reads the same in any encoding; the shell word is printable ASCII already and
contains no comment's closer, so that every comment function leaves the regenerate line as
it is, and it can be copied from any generated file and run.
"""

from __future__ import annotations

import re

from markupsafe import escape

#: what a POSIX shell reads as itself, unquoted
_PLAIN_WORD = re.compile(r"[A-Za-z0-9_./:=@%+,-]+")
#: printable ASCII, and the rest
_RUNS = re.compile(r"[ -~]+|[^ -~]+")
_UNPRINTABLE = re.compile(r"[^ -~]")
#: the places between two characters that would open or close a C or an ST comment
_CLOSERS = re.compile(r"(?<=\*)(?=/)|(?<=/)(?=\*)|(?<=\()(?=\*)|(?<=\*)(?=\))")


def printable(text: str) -> str:
    """Printable ASCII: each control or non-ASCII character as Python's escape (`\\n`,
    `\\xe9`, `\\u2013`; a lone surrogate, an undecodable byte of a file name, `\\udcff`).
    A backslash stays itself: in a comment the text is read, not decoded, and the shell
    word's escapes must stay runnable."""
    return _UNPRINTABLE.sub(lambda c: c.group().encode("unicode_escape").decode("ascii"), text)


def c_comment(text: str) -> str:
    """Text inside `/* ... */`: printable, with `*/` and `/*` split by a backslash."""
    return _CLOSERS.sub("\\\\", printable(text))


def cmake_comment(text: str) -> str:
    """Text after `# ` on one line of a CMakeLists.txt (the comment ends at the line's end)."""
    return printable(text)


def st_comment(text: str) -> str:
    """Text inside an IEC 61131-3 comment `(* ... *)`, which may nest and, since the third
    edition, be `/* ... */` too: printable, with `(*`, `*)`, `/*` and `*/` split by a
    space."""
    return _CLOSERS.sub(" ", printable(text))


def xml_text(text: str) -> str:
    """Character data of an XML element or attribute: printable, with & < > " ' as
    references."""
    return str(escape(printable(text)))


def xml_cdata(text: str) -> str:
    """The content of a CDATA section: a `]]>` inside it closes the section and opens
    another (the only thing CDATA cannot hold)."""
    return text.replace("]]>", "]]]]><![CDATA[>")


def shell_word(text: str) -> str:
    """`text` as one word for a POSIX shell (and bash, zsh), in printable ASCII without a
    comment's closer: plain when it is plain, else in single quotes, each printable run
    quoted, any other character as its UTF-8 bytes in `$'\\ooo'`, and an empty pair of
    quotes between the two characters of `*/`, `/*`, `(*` or `*)`."""
    if _PLAIN_WORD.fullmatch(text):
        return text
    pieces = []
    for run in _RUNS.findall(text) or [""]:
        if not run or " " <= run[0] <= "~":
            pieces.append(_CLOSERS.sub("''", "'" + run.replace("'", "'\\''") + "'"))
        else:
            octets = run.encode("utf-8", "surrogateescape")
            pieces.append("$'" + "".join(f"\\{b:03o}" for b in octets) + "'")
    return "".join(pieces)
