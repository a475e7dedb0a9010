"""Files -> modules: reading .crl files and following `#include`.

Owns: file I/O for sources, include resolution (relative to the including file), and the
include_error cases (missing, unreadable, cyclic). Does not own: parsing (parse.py) or meaning.

Invariant: the returned items are in program order, an include's items standing where the
`#include` stood; a file included twice by different routes (a diamond) is read once.
"""

from __future__ import annotations

from pathlib import Path

from crl.errors import IncludeError, Source, Span, UsageError
from crl.syntax import nodes as n
from crl.syntax.parse import parse_text


def read_source(path: Path, span: Span | None = None) -> Source:
    """The text of a file as a Source, or a clear error naming the file."""
    error = IncludeError if span is not None else UsageError
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise error(f"no such file: {path}", span, hint="check the path; includes are relative to the including file"
                    if span else "check the path") from None
    except IsADirectoryError:
        raise error(f"{path} is a directory, not a .crl file", span) from None
    except OSError as exc:
        raise error(f"cannot read {path}: {exc.strerror}", span) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{path} is not UTF-8 text (byte {exc.start})", span) from None
    # Some editors start UTF-8 files with a byte-order mark; it is not text, and columns do not count it.
    return Source(str(path), text.removeprefix("\ufeff"))


def load_items(path: str | Path, text: str | None = None) -> list[n.Item]:
    """Every item of `path` and of what it includes, includes expanded in place.

    With `text`, that text is the root source (named `path`, its includes resolved from the
    directory `path` names or, for an inline source, the current directory).
    """
    root = Path(path)
    items: list[n.Item] = []
    seen: set[Path] = set()
    # Iterative depth-first walk: a frame is (resolved path, remaining items of that file).
    stack: list[tuple[Path, list[n.Item]]] = []
    active: list[Path] = []

    def enter(file: Path, span: Span | None) -> None:
        resolved = file.resolve()
        if resolved in active:
            chain = " -> ".join(str(p.name) for p in active[active.index(resolved):] + [resolved])
            raise IncludeError(f"include cycle: {chain}", span, hint="remove one of the #include lines in the cycle")
        if resolved in seen:
            return
        seen.add(resolved)
        source = Source(str(file), text) if file is root and text is not None else read_source(file, span)
        module = parse_text(source.text, source)
        active.append(resolved)
        stack.append((file, list(reversed(module.items))))

    enter(root, None)
    while stack:
        file, pending = stack[-1]
        if not pending:
            stack.pop()
            active.pop()
            continue
        item = pending.pop()
        if isinstance(item, n.Include):
            enter(file.parent / item.path, item.span)
        else:
            items.append(item)
    return items
