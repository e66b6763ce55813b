"""lxml helpers: parse with true line numbers, validate against an XSD, report every problem.

Three pieces, used by the XML task sets (:mod:`ocra_control.taskset`) and usable for any
XML format of the project:

* :func:`read_xml` parses a file name, a :class:`~pathlib.Path`, XML text or bytes. A document
  may be one root element, or (as OCRA's task sets are) a flat sequence of top-level
  elements: those are wrapped in a synthetic root element *on the same line*, so that every
  element keeps its true ``sourceline``. DTDs and entities are refused (no XXE), nothing is
  fetched from the network.
* :class:`XmlSchema` validates a parsed tree against an XSD with checks of its own: it reads
  the XSD to know, for every element, the children and attributes it may have and what each
  value must look like (the simple types' facets, and their ``xs:documentation`` for the
  words), and writes ``file:line: what is wrong; expected what`` sentences, unknown names
  with close matches. No message depends on libxml2's wording; libxml2 validates too, as a
  safety net for rules these checks do not cover. Each value is converted once, there: the
  typed values (numbers, booleans, integers, lists, names) are kept in a
  :class:`TypedValues` for the reader.
* :class:`Problems` collects ``(line, message)`` pairs and raises them all at once as one
  :class:`~ocra_utils.errors.TaskSetError` (``problems`` holds one ``file:line: message``
  string per problem, sorted by line).

Only the first *syntax* error of a document is reported (libxml2's later messages are almost
always consequences of the first); *schema* errors are all reported, in one linear pass.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lxml import etree

from .errors import TaskSetError, close_matches

__all__ = [
    "MAX_DOCUMENT_BYTES",
    "AttributeInfo",
    "ElementInfo",
    "Problems",
    "TypedValues",
    "XmlDocument",
    "XmlSchema",
    "XmlWarning",
    "expected_phrase",
    "read_xml",
]

_XS = "{http://www.w3.org/2001/XMLSchema}"

#: What the XSD built-in types accept, in words.
_BUILTIN_DOCS = {
    "double": "a number (like 10, 0.5 or 1e-3)",
    "float": "a number (like 10, 0.5 or 1e-3)",
    "decimal": "a decimal number",
    "integer": "an integer",
    "int": "an integer",
    "nonNegativeInteger": "an integer >= 0",
    "positiveInteger": "an integer >= 1",
    "boolean": "true or false",
    "string": "text",
    "token": "text",
    "NMTOKEN": "a name without spaces",
}


def expected_phrase(options: Iterable[str], quote: str = "'") -> str:
    """``'a', 'b' or 'c'`` (or ``<a>, <b> or <c>`` with ``quote="<>"``)."""
    opts = [f"<{o}>" if quote == "<>" else f"{quote}{o}{quote}" for o in options]
    if not opts:
        return "nothing"
    if len(opts) == 1:
        return opts[0]
    return ", ".join(opts[:-1]) + " or " + opts[-1]


def _did_you_mean(name: str, candidates: Iterable[str], quote: str = "'") -> str:
    found = close_matches(name, candidates)
    if not found:
        return ""
    return " (did you mean " + expected_phrase(found, quote) + "?)"


# ====================================================================== problems
class Problems:
    """Collects the problems of one document and raises them together.

    Args:
        source: the file name (or ``"<string>"``) that prefixes every message.
    """

    def __init__(self, source: str) -> None:
        self.source = source
        self._items: list[tuple[int | None, str]] = []
        self._seen: set[tuple[int | None, str]] = set()

    def add(self, line: int | None, message: str) -> None:
        """Record ``message`` (``what is wrong; expected what``) at 1-based ``line``."""
        item = (line, message)
        if item not in self._seen:
            self._seen.add(item)
            self._items.append(item)

    def __len__(self) -> int:
        return len(self._items)

    def __bool__(self) -> bool:
        return bool(self._items)

    @property
    def lines(self) -> set[int]:
        """The lines that have at least one problem."""
        return {line for line, _ in self._items if line is not None}

    def messages(self) -> list[str]:
        """``file:line: message`` strings, sorted by line (stable)."""
        def key(item: tuple[int | None, str]) -> int:
            return -1 if item[0] is None else item[0]

        out = []
        for line, msg in sorted(self._items, key=key):
            where = self.source if line is None else f"{self.source}:{line}"
            out.append(f"{where}: {msg}")
        return out

    def error(self) -> TaskSetError:
        """One :class:`TaskSetError` carrying every problem (call only when there are some)."""
        def key(item: tuple[int | None, str]) -> int:
            return -1 if item[0] is None else item[0]

        first_line, first_msg = sorted(self._items, key=key)[0]
        return TaskSetError(first_msg, self.source, first_line, problems=self.messages())

    def raise_if_any(self) -> None:
        """Raise :meth:`error` if a problem was recorded."""
        if self._items:
            raise self.error()


# ====================================================================== reading
@dataclass
class XmlDocument:
    """A parsed document.

    Attributes:
        root: the root element (the synthetic one when ``wrapped``).
        source: the file name, or ``"<string>"`` for text.
        wrapped: whether the top-level elements were wrapped in a synthetic root.
    """

    root: etree._Element
    source: str
    wrapped: bool


_DECL = re.compile(rb"\A(\xef\xbb\xbf)?<\?xml\b.*?\?>", re.DOTALL)


#: The largest document :func:`read_xml` reads [bytes]. Task sets are a few kilobytes; 4 MiB
#: (some 120 000 tasks) loads in about 3 s; beyond it the document is refused at once.
MAX_DOCUMENT_BYTES = 4 * 1024 * 1024


def _too_large(size: str, name: str) -> TaskSetError:
    return TaskSetError(
        f"the document is too large ({size}); expected at most {MAX_DOCUMENT_BYTES} bytes "
        f"(ocra_utils.xml.MAX_DOCUMENT_BYTES)", name)


def _load_bytes(source: str | bytes | Path) -> tuple[bytes, str]:
    """The document's bytes and its name for messages."""
    if isinstance(source, (bytes, bytearray)):
        if len(source) > MAX_DOCUMENT_BYTES:
            raise _too_large(f"{len(source)} bytes", "<string>")
        return bytes(source), "<string>"
    if isinstance(source, str) and "<" in source:
        if len(source) > MAX_DOCUMENT_BYTES:
            raise _too_large(f"{len(source)} characters", "<string>")
        try:
            data = source.encode("utf-8")
        except UnicodeEncodeError as exc:
            raise TaskSetError(
                f"the text holds a character that is not valid Unicode "
                f"({source[exc.start]!r} at index {exc.start}, a lone surrogate); expected "
                "valid Unicode text", "<string>", source.count("\n", 0, exc.start) + 1,
            ) from None
        match = _DECL.match(data)
        if match:  # the text is already decoded: its encoding declaration no longer holds
            decl = match.group(0)
            data = b'<?xml version="1.0" encoding="UTF-8"?>' + b"\n" * decl.count(b"\n") + \
                data[match.end():]
        return data, "<string>"
    if not isinstance(source, (str, Path)):
        raise TaskSetError(
            f"cannot read a task set from a {type(source).__name__}; expected a file path, "
            "XML text or bytes"
        )
    name = str(source)
    try:
        path = Path(source)
        with path.open("rb") as stream:  # a bounded read: /dev/zero ends here too
            data = stream.read(MAX_DOCUMENT_BYTES + 1)
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the path
        reason = (exc.strerror if isinstance(exc, OSError) else None) or str(exc) \
            or type(exc).__name__
        raise TaskSetError(
            f"cannot read the file ({reason}); expected the path of a readable XML file",
            source=name.replace("\x00", "\\0"),
        ) from None
    if len(data) > MAX_DOCUMENT_BYTES:
        raise _too_large(f"more than {MAX_DOCUMENT_BYTES} bytes", name)
    return data, name


def _parser() -> etree.XMLParser:
    # a fresh parser per document: lxml's error log belongs to the parser
    return etree.XMLParser(
        resolve_entities=False, no_network=True, load_dtd=False, dtd_validation=False,
        huge_tree=False, remove_comments=False, remove_pis=False,
    )


_MISMATCH = re.compile(r"Opening and ending tag mismatch: (\S+) line (\d+) and (\S+)")
_PREMATURE = re.compile(r"Premature end of data in tag (\S+) line (\d+)")
_ENTITY = re.compile(r"Entity '([^']*)' not defined")


_COMMENTS = re.compile(rb"<!--.*?-->|<!\[CDATA\[.*?\]\]>|<\?.*?\?>", re.DOTALL)
_TAGS = re.compile(rb"<(/?)([A-Za-z_][\w.\-:]*)(?:\s[^<>]*?)?(/?)>")


def _open_before(data: bytes, line: int) -> list[str]:
    """Names of the elements still open at the start of ``line`` (a light tag scan)."""
    cut = 0
    for _ in range(line - 1):
        nxt = data.find(b"\n", cut)
        if nxt < 0:
            break
        cut = nxt + 1
    head = _COMMENTS.sub(lambda m: b"\n" * m.group(0).count(b"\n"), data[:cut])
    stack: list[str] = []
    for closing, name, empty in _TAGS.findall(head):
        tag = name.decode("utf-8", "replace")
        if empty:
            continue
        if not closing:
            stack.append(tag)
        elif tag in stack:
            while stack and stack.pop() != tag:
                pass
    return stack


def _syntax_problem(
    err: etree._LogEntry, wrapped: bool, wrapper: str, last_line: int, data: bytes
) -> tuple[int, str]:
    """One libxml2 syntax error as ``(line, message)``."""
    msg = err.message.strip()
    line = err.line or 1
    kind = err.type_name
    m = _MISMATCH.match(msg)
    if m:
        opened, opened_line, closing = m.group(1), int(m.group(2)), m.group(3)
        if wrapped and closing == wrapper and line >= last_line:
            return opened_line, (
                f"element <{opened}> is not closed (found the end of the file); expected "
                f"</{opened}>, or a self-closing <{opened} ... />"
            )
        still_open = _open_before(data, line)
        if closing not in still_open[:-1]:  # closes nothing that is open: a stray tag
            return line, (
                f"closing tag </{closing}> matches no open element (<{opened}>, opened on "
                f"line {opened_line}, is the innermost); expected </{opened}>, or no closing tag"
            )
        return opened_line, (
            f"element <{opened}> is not closed (found </{closing}> on line {line}); expected "
            f"</{opened}>, or a self-closing <{opened} ... />"
        )
    m = _PREMATURE.match(msg)
    if m:
        tag, opened_line = m.group(1), int(m.group(2))
        return opened_line, (
            f"element <{tag}> is not closed before the end of the file; expected </{tag}>"
        )
    m = _ENTITY.match(msg)
    if m:
        return line, (
            f"unknown entity '&{m.group(1)};'; expected one of &amp; &lt; &gt; &quot; &apos; "
            "or a character reference like &#176;"
        )
    if kind == "ERR_HYPHEN_IN_COMMENT" or "Double hyphen within comment" in msg:
        return line, "'--' inside a comment; expected comments without '--' (XML forbids it)"
    if kind == "ERR_COMMENT_NOT_FINISHED" or "Comment not terminated" in msg:
        return line, "a comment is not closed; expected '-->' at its end"
    if kind == "ERR_DOCUMENT_EMPTY":
        return line, "the document has no element; expected XML elements"
    if kind == "ERR_ATTRIBUTE_REDEFINED":
        return line, f"an attribute is given twice ({msg}); expected each attribute once"
    if kind in ("ERR_LT_IN_ATTRIBUTE", "ERR_ATTRIBUTE_NOT_FINISHED", "ERR_SPACE_REQUIRED",
                "ERR_ATTRIBUTE_WITHOUT_VALUE", "ERR_ATTRIBUTE_NOT_STARTED"):
        return line, (
            f"malformed attribute ({msg}); expected name=\"value\" with the value in quotes "
            "and '<' written as &lt;"
        )
    if kind == "ERR_DOCUMENT_END":
        return line, (
            "unexpected content after the end of the document (a stray closing tag?); "
            "expected every element to be opened before it is closed"
        )
    if kind == "ERR_NAME_REQUIRED" or kind == "ERR_GT_REQUIRED":
        return line, f"malformed tag ({msg}); expected <name attribute=\"value\" ...>"
    return line, f"malformed XML ({msg}); expected well-formed XML"


def _parse(data: bytes, source: str, wrapped: bool, wrapper: str) -> etree._Element:
    parser = _parser()
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as exc:
        entries = list(parser.error_log) or list(exc.error_log)[-1:]
        problems = Problems(source)
        last = data.count(b"\n") + 1
        if entries:
            line, msg = _syntax_problem(entries[0], wrapped, wrapper, last, data)
        else:
            line, msg = (exc.lineno or 1), f"malformed XML ({exc.msg}); expected well-formed XML"
        problems.add(line, msg)
        raise problems.error() from None
    if root is None:
        raise TaskSetError("the document has no element; expected XML elements", source, 1)
    return root


class XmlWarning(UserWarning):
    """Something in a document that is read, but probably not as its author meant."""


def _refuse_doctype(data: bytes, name: str) -> None:
    """A document that did not parse: if it has a DOCTYPE (in any encoding), say so."""
    for encoding in ("utf-8", "utf-16", "utf-32"):
        try:
            text = data.decode(encoding)
        except UnicodeDecodeError:
            continue
        at = text.upper().find("<!DOCTYPE")
        if at >= 0:
            raise TaskSetError(_NO_DTD, name, text.count("\n", 0, at) + 1)


_NO_DTD = ("DOCTYPE declarations are not allowed (no DTDs, no custom entities); expected "
           "plain XML")


def _refuse_dtd(root: etree._Element, name: str, data: bytes) -> None:
    """Refuse a parsed document that declares a DTD or holds entity references.

    Decided on the parsed document, whatever its encoding (UTF-16 and UTF-32 documents hide
    a DOCTYPE from a search of the raw bytes). The parser neither loads DTDs nor resolves
    entities nor uses the network (:func:`_parser`), so nothing was expanded.
    """
    tree = root.getroottree()
    info = tree.docinfo
    if info.doctype or tree.docinfo.internalDTD is not None:
        _refuse_doctype(data, name)  # raises with the DOCTYPE's line when it finds it
        raise TaskSetError(_NO_DTD, name, 1)
    for entity in root.iter(etree.Entity):
        raise TaskSetError(
            f"entity reference {entity.text} is not allowed; expected plain text (or "
            "&amp; &lt; &gt; &quot; &apos; and character references)",
            name, entity.getparent().sourceline if entity.getparent() is not None else 1)


def read_xml(
    source: str | bytes | Path, *, root_tag: str, item_tag: str | None = None,
    accept_roots: Iterable[str] = (),
) -> XmlDocument:
    """Parse a document whose root is ``<root_tag>``, or a sequence of ``<item_tag>`` elements.

    Args:
        source: a path (``str`` without ``<`` or :class:`~pathlib.Path`), XML text, or bytes.
        root_tag: the expected root element.
        item_tag: if given, documents made of one or several top-level ``<item_tag>``
            elements are accepted and wrapped in a synthetic ``<root_tag>`` (its
            ``wrapped`` flag is set). Line numbers stay those of the source.
        accept_roots: other root names read as ``<root_tag>`` silently; any other root
            is read as ``<root_tag>`` too, with an :class:`XmlWarning`.

    Raises:
        TaskSetError: unreadable or too large a file (:data:`MAX_DOCUMENT_BYTES`), invalid
            Unicode, a DTD or an entity reference, a syntax error (the first one).
    """
    data, name = _load_bytes(source)
    if not data.strip():
        raise TaskSetError(
            f"the document is empty; expected a <{root_tag}> element"
            + (f" or <{item_tag}> elements" if item_tag else ""),
            name, 1,
        )
    try:
        root = _parse(data, name, False, root_tag)
    except TaskSetError as exc:
        if item_tag is None or "unexpected content after the end" not in str(exc):
            _refuse_doctype(data, name)  # a DTD makes other errors; say what is wrong
            raise
        root = None  # several top-level elements: wrap them below
    if root is not None:
        _refuse_dtd(root, name, data)
    if root is not None and root.tag == root_tag:
        return XmlDocument(root, name, False)
    if root is not None and root.tag != item_tag:
        # any wrapping root is read as <root_tag> (lines are kept); a name other than the
        # usual ones gets a warning
        tag = root.tag if isinstance(root.tag, str) else "?"
        if tag not in accept_roots:
            warnings.warn(
                f"{name}:{root.sourceline}: root element <{tag}> read as <{root_tag}>; "
                f"expected <{root_tag}>" + (f" or top-level <{item_tag}> elements"
                                             if item_tag else ""),
                XmlWarning, stacklevel=2)
        root.tag = root_tag
        return XmlDocument(root, name, False)
    # wrap: open the synthetic root right after the XML declaration, on the same line
    m = _DECL.match(data)
    cut = m.end() if m else (3 if data.startswith(b"\xef\xbb\xbf") else 0)
    wrapped_data = data[:cut] + f"<{root_tag}>".encode() + data[cut:] + f"</{root_tag}>".encode()
    root = _parse(wrapped_data, name, True, root_tag)
    _refuse_dtd(root, name, data)
    for child in root:
        if child.tag == root_tag:
            raise TaskSetError(
                f"<{root_tag}> must be the only top-level element; expected either one "
                f"<{root_tag}> root or top-level <{item_tag}> elements, not both",
                name, child.sourceline,
            )
    return XmlDocument(root, name, True)


# ====================================================================== schema
@dataclass
class AttributeInfo:
    """One attribute an element may have: its type name, what it accepts, whether required."""

    name: str
    type: str
    doc: str
    required: bool = False


@dataclass
class ElementInfo:
    """What the schema allows for one element (found by its path from the root)."""

    path: str
    children: list[str] = field(default_factory=list)
    attributes: dict[str, AttributeInfo] = field(default_factory=dict)
    text_type: str | None = None
    text_doc: str = ""
    doc: str = ""


def _local(type_name: str) -> str:
    return type_name.split(":", 1)[1] if ":" in type_name else type_name


def _documentation(node: etree._Element) -> str:
    doc = node.find(f"{_XS}annotation/{_XS}documentation")
    if doc is None or not doc.text:
        return ""
    return " ".join(doc.text.split())


class TypedValues:
    """The values :meth:`XmlSchema.validate` converted, by element: what a reader reads
    instead of parsing the text again.

    :meth:`attr` gives an attribute's typed value, :meth:`text` the element's text's (see
    :meth:`XmlSchema.convert` for the types). A value the schema refused reads as ``None``
    (its problem is already reported); an element the validation did not reach raises
    ``LookupError``.
    """

    _REFUSED = object()

    def __init__(self) -> None:
        self._values: dict[tuple[etree._Element, str | None], Any] = {}

    def record(self, element: etree._Element, attr: str | None, typed: Any,
               ok: bool = True) -> None:
        """Keep the typed value of ``element``'s attribute ``attr`` (``None``: its text)."""
        self._values[element, attr] = typed if ok else self._REFUSED

    def attr(self, element: etree._Element, name: str) -> Any:
        """The typed value of attribute ``name``, or ``None`` if absent or refused."""
        if name not in element.attrib:
            return None
        return self._get(element, name)

    def text(self, element: etree._Element) -> Any:
        """The typed value of the element's text, or ``None`` if refused."""
        return self._get(element, None)

    def _get(self, element: etree._Element, key: str | None) -> Any:
        try:
            typed = self._values[element, key]
        except KeyError:
            what = "its text" if key is None else f"attribute {key!r}"
            raise LookupError(f"<{element.tag}> (line {element.sourceline}): {what} was not "
                              "validated; expected an element the schema checked") from None
        return None if typed is self._REFUSED else typed


class XmlSchema:
    """An XSD, ready to validate trees and to explain what each element may contain.

    Args:
        path: the ``.xsd`` file (no namespace, named types referenced with ``type="name"``).
        text: the XSD's text, when it is generated rather than read from ``path`` (``path``
            then only names it).
    """

    def __init__(self, path: str | Path, *, text: bytes | None = None) -> None:
        self.path = Path(path)
        if text is None:
            doc = etree.parse(str(self.path), _parser())
        else:
            doc = etree.ElementTree(etree.fromstring(text, _parser()))
        self.schema = etree.XMLSchema(doc)
        xsd = doc.getroot()
        self._complex = {t.get("name"): t for t in xsd.findall(f"{_XS}complexType")}
        self._simple = {t.get("name"): t for t in xsd.findall(f"{_XS}simpleType")}
        self._groups = {g.get("name"): g for g in xsd.findall(f"{_XS}attributeGroup")}
        self.elements: dict[str, ElementInfo] = {}
        for decl in xsd.findall(f"{_XS}element"):
            self._walk(decl, "", 0)

    # ------------------------------------------------------------------ index
    def type_doc(self, type_name: str | None) -> str:
        """What values of ``type_name`` look like, in words."""
        if not type_name:
            return "text"
        local = _local(type_name)
        node = self._simple.get(local)
        if node is not None:
            doc = _documentation(node)
            if doc:
                return doc
            restriction = node.find(f"{_XS}restriction")
            if restriction is not None:
                values = [e.get("value") for e in restriction.findall(f"{_XS}enumeration")]
                if values:
                    return expected_phrase(values)
                return self.type_doc(restriction.get("base"))
            if node.find(f"{_XS}list") is not None:
                item = node.find(f"{_XS}list").get("itemType")
                return f"a list of {self.type_doc(item)} separated by spaces"
        return _BUILTIN_DOCS.get(local, local)

    def _attributes(self, node: etree._Element, out: dict[str, AttributeInfo]) -> None:
        for child in node:
            if child.tag == f"{_XS}attribute":
                name = child.get("name")
                typ = child.get("type", "xs:string")
                doc = _documentation(child)
                out[name] = AttributeInfo(
                    name, typ, doc or self.type_doc(typ), child.get("use") == "required"
                )
            elif child.tag == f"{_XS}attributeGroup" and child.get("ref"):
                group = self._groups.get(_local(child.get("ref")))
                if group is not None:
                    self._attributes(group, out)

    def _particles(self, node: etree._Element) -> list[etree._Element]:
        out = []
        for child in node:
            if child.tag == f"{_XS}element":
                out.append(child)
            elif child.tag in (f"{_XS}sequence", f"{_XS}choice", f"{_XS}all"):
                out.extend(self._particles(child))
        return out

    def _walk(self, decl: etree._Element, parent: str, depth: int) -> None:
        name = decl.get("name")
        path = f"{parent}/{name}" if parent else name
        info = ElementInfo(path, doc=_documentation(decl))
        self.elements[path] = info
        if depth > 16:
            return
        ctype = decl.find(f"{_XS}complexType")
        typ = decl.get("type")
        if ctype is None and typ is not None and _local(typ) in self._complex:
            ctype = self._complex[_local(typ)]
        if ctype is None:
            info.text_type = typ or "xs:string"
            info.text_doc = self.type_doc(info.text_type)
            return
        self._attributes(ctype, info.attributes)
        simple = ctype.find(f"{_XS}simpleContent")
        if simple is not None:
            ext = simple.find(f"{_XS}extension")
            if ext is not None:
                info.text_type = ext.get("base")
                info.text_doc = self.type_doc(info.text_type)
                self._attributes(ext, info.attributes)
            return
        children = self._particles(ctype)
        info.children = [c.get("name") for c in children]
        for child in children:
            self._walk(child, path, depth + 1)

    def info(self, path: str) -> ElementInfo | None:
        """The :class:`ElementInfo` of an element path like ``taskset/task/params``."""
        return self.elements.get(path)

    # ------------------------------------------------------------------ validation
    def validate(self, root: etree._Element, problems: Problems,
                 values: TypedValues | None = None) -> list[etree._Element]:
        """Check ``root`` against the schema; add one problem per error; return the faulty
        elements. ``values``, if given, receives the typed value of every attribute and of
        every text of simple content (:meth:`convert`): the reader reads them from there.

        The checks are this class's own, driven by the schema's index (:meth:`info`): the
        element names each element may contain, its attributes (known, required) and the
        form of every value (the XSD simple types: numbers, booleans, integers, patterns,
        enumerations, ranges, lists). Every problem of the document is found in one linear
        pass, and no message depends on libxml2's wording. libxml2 still validates the tree
        as a safety net: a rule the checks above do not cover (e.g. a ``maxOccurs``) is
        reported with libxml2's own sentence. ``root`` is never modified.
        """
        faulty: list[etree._Element] = []
        roots = [p for p in self.elements if "/" not in p]
        if root.tag not in roots:
            problems.add(root.sourceline, (
                f"unknown root element <{root.tag}>; expected {expected_phrase(roots, '<>')}"
                f"{_did_you_mean(str(root.tag), roots, '<>')}"
            ))
            return [root]
        stack = [(root, root.tag)]
        values = TypedValues() if values is None else values
        while stack:
            element, path = stack.pop()
            stack.extend(self._check_element(element, path, problems, faulty, values))
        if not faulty and not self._valid(root.getroottree()):
            for err in self.schema.error_log:
                msg = " ".join(err.message.split())
                problems.add(err.line or root.sourceline,
                             f"{msg}; expected a document that follows the schema")
            faulty.append(root)
        return faulty

    def _check_element(
        self, element: etree._Element, path: str, problems: Problems,
        faulty: list[etree._Element], values: TypedValues,
    ) -> list[tuple[etree._Element, str]]:
        """Check one element (attributes, text, child names); return its children to check."""
        info = self.elements[path]
        tag = str(element.tag)
        line = element.sourceline
        bad = False
        for attr, value in element.attrib.items():
            known = info.attributes.get(attr)
            if known is None:
                allowed = list(info.attributes)
                problems.add(line, (
                    f"<{tag}> takes no attributes, got {attr}=\"...\"; expected <{tag}> alone"
                    if not allowed else
                    f"unknown attribute '{attr}' on <{tag}>; expected "
                    f"{expected_phrase(allowed)}{_did_you_mean(attr, allowed)}"
                ))
                bad = True
                continue
            typed, fault = self.convert(known.type, value)
            values.record(element, attr, typed, fault is None)
            if fault is not None:
                problems.add(line, _value_message(
                    f"attribute {attr}=\"{value}\" of <{tag}>", fault, known.doc))
                bad = True
        for attr, known in info.attributes.items():
            if known.required and attr not in element.attrib:
                problems.add(line, f"<{tag}> has no '{attr}' attribute; expected "
                             f"{attr}=\"...\" ({known.doc})")
                bad = True
        kids = [k for k in element if isinstance(k.tag, str)]
        text = "".join([element.text or "", *((k.tail or "") for k in element)])
        out: list[tuple[etree._Element, str]] = []
        if info.text_type is not None:  # simple content: text only
            if kids:
                problems.add(line, f"<{tag}> must contain text only, not elements; expected "
                             f"{info.text_doc or 'text'}")
                bad = True
            else:
                typed, fault = self.convert(info.text_type, element.text or "")
                values.record(element, None, typed, fault is None)
                if fault is not None:
                    doc = info.text_doc or "a valid value"
                    value = " ".join((element.text or "").split())
                    if fault[0] == "item":  # the list item that is wrong
                        value, fault = fault[1], ("form", "")
                    if fault[0] == "minLength" and not value:
                        problems.add(line, f"<{tag}> is empty; expected {doc}")
                    else:
                        problems.add(line, _value_message(f"the text '{value}' of <{tag}>",
                                                          fault, doc))
                    bad = True
        elif not info.children:  # empty content: attributes only
            if kids or text.strip():
                problems.add(line, f"<{tag}> must be empty; expected <{tag} ... /> with "
                             "attributes only")
                bad = True
        else:  # element-only content
            if text.strip():
                problems.add(line, f"<{tag}> must contain only elements, not text; expected "
                             f"{expected_phrase(info.children, '<>')} elements")
                bad = True
            allowed = list(dict.fromkeys(info.children))
            for kid in kids:
                if kid.tag in allowed:
                    out.append((kid, f"{path}/{kid.tag}"))
                    continue
                known = any(p.rsplit("/", 1)[-1] == kid.tag for p in self.elements)
                what = (f"element <{kid.tag}> is not allowed here" if known
                        else f"unknown element <{kid.tag}>")
                problems.add(kid.sourceline, (
                    f"{what} inside <{tag}>; expected {expected_phrase(allowed, '<>')}"
                    f"{'' if known else _did_you_mean(str(kid.tag), allowed, '<>')}"
                ))
                faulty.append(kid)
        if bad:
            faulty.append(element)
        return out

    # ------------------------------------------------------------------ values
    def value_fault(self, type_name: str, value: str) -> tuple[str, str] | None:
        """Why ``value`` is not of the XSD type ``type_name``: ``(facet, limit)``, with facet
        ``"form"`` (not of the base type), ``"item"`` (a list item is not: ``limit`` is that
        item), ``minInclusive``..., ``enumeration``, ``pattern`` or ``minLength``; ``None``
        when it is."""
        return self.convert(type_name, value)[1]

    def convert(self, type_name: str, value: str) -> tuple[Any, tuple[str, str] | None]:
        """``(typed value, None)`` for a ``value`` of the XSD type ``type_name``, or
        ``(None, fault)`` (the fault as :meth:`value_fault` says it).

        The typed value: a ``float`` (``xs:double``...: ``INF`` and ``NaN`` included), an
        ``int`` (the integer types), a ``bool`` (``xs:boolean``), a ``list`` of items (list
        types), the whitespace-collapsed text (``xs:token`` and its restrictions), else the
        text as it is; a restriction's is its base type's.
        """
        local = _local(type_name)
        node = self._simple.get(local)
        if node is None:
            return _builtin_value(local, value)
        lst = node.find(f"{_XS}list")
        if lst is not None:
            item = lst.get("itemType", "xs:string")
            items = []
            for token in value.split():
                typed, fault = self.convert(item, token)
                if fault is not None:
                    return None, ("item", token)
                items.append(typed)
            return items, None
        restriction = node.find(f"{_XS}restriction")
        if restriction is None:
            return value, None
        base = restriction.get("base", "xs:string")
        typed, fault = self.convert(base, value)
        if fault is not None:
            return None, fault
        collapsed = value if _local(base) == "string" else " ".join(value.split())
        fault = _facet_fault(restriction, collapsed, typed)
        return (None, fault) if fault is not None else (typed, None)

    def _valid(self, tree: etree._ElementTree) -> bool:
        try:
            return bool(self.schema.validate(tree))
        except etree.Error as exc:  # libxml2's "internal error" on odd nodes
            raise TaskSetError(f"the document cannot be validated ({exc}); expected plain "
                               "XML elements, attributes and text") from None


_DOUBLE = re.compile(r"[+-]?((\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?|INF)|-INF|NaN")
_INTEGER = re.compile(r"[+-]?\d+")


def _builtin_value(local: str, value: str) -> tuple[Any, tuple[str, str] | None]:
    """``(typed value, None)`` or ``(None, fault)`` for the XSD built-in type ``local``."""
    v = value.strip()
    form = (None, ("form", ""))
    if local in ("double", "float", "decimal"):
        return (float(v), None) if _DOUBLE.fullmatch(v) else form
    if local == "boolean":
        return (v in ("true", "1"), None) if v in ("true", "false", "1", "0") else form
    if local in ("integer", "int", "long", "nonNegativeInteger", "positiveInteger"):
        if not _INTEGER.fullmatch(v):
            return form
        n = int(v)
        if (local == "nonNegativeInteger" and n < 0) or (local == "positiveInteger" and n < 1):
            return form
        return n, None
    if local in ("token", "NMTOKEN"):
        return " ".join(value.split()), None
    return value, None  # string...: any text, as it is


def _facet_fault(restriction: etree._Element, collapsed: str, typed: Any) -> tuple[str, str] | None:
    """The first facet of an ``xs:restriction`` that a value breaks (``None``: none)."""
    enums = [e.get("value") for e in restriction.findall(f"{_XS}enumeration")]
    if enums and collapsed not in enums:
        return ("enumeration", "")
    patterns = [e.get("value") for e in restriction.findall(f"{_XS}pattern")]
    if patterns and not any(re.fullmatch(p, collapsed) for p in patterns):
        return ("pattern", "")
    for facet in ("minLength", "maxLength", "length"):
        limit = restriction.find(f"{_XS}{facet}")
        if limit is None:
            continue
        n, size = int(limit.get("value")), len(collapsed)
        if (facet == "minLength" and size < n) or (facet == "maxLength" and size > n) \
                or (facet == "length" and size != n):
            return (facet, str(n))
    for facet in ("minInclusive", "minExclusive", "maxInclusive", "maxExclusive"):
        limit = restriction.find(f"{_XS}{facet}")
        if limit is None:
            continue
        x, bound = float(typed), float(limit.get("value"))
        ok = {"minInclusive": x >= bound, "minExclusive": x > bound,
              "maxInclusive": x <= bound, "maxExclusive": x < bound}[facet]
        if not ok:
            return (facet, limit.get("value"))
    return None


def _value_message(target: str, fault: tuple[str, str], doc: str) -> str:
    """``target <what is wrong>; expected <doc>`` for a value fault of :meth:`value_fault`."""
    facet, limit = fault
    words = {
        "minInclusive": f"is below the minimum {limit}",
        "minExclusive": f"must be greater than {limit}",
        "maxInclusive": f"is above the maximum {limit}",
        "maxExclusive": f"must be less than {limit}",
        "enumeration": "is not an allowed value",
        "pattern": "has the wrong form",
        "minLength": "has the wrong form",
        "maxLength": "has the wrong form",
        "length": "has the wrong form",
    }.get(facet, "is not valid")
    return f"{target} {words}; expected {doc}"
