"""A multipart/form-data request body streamed to disk as it arrives.

Starlette's own form parser spools files to a temporary folder (often another disk than the
data folder) and copies them again afterwards; this parser writes the one file part
straight to its final place in chunks, counts the bytes as they come (a body without a
Content-Length is limited too) and keeps only the small text fields in memory. Whatever
goes wrong, the partial file is removed.
"""

from __future__ import annotations

import re
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

from fastapi import HTTPException, Request
from python_multipart.multipart import MultipartParser, parse_options_header
from starlette.concurrency import run_in_threadpool

__all__ = ["ReceivedUpload", "receive_upload", "MAX_FIELD_BYTES"]

#: Largest text field accepted (a seed.json is a few kB).
MAX_FIELD_BYTES = 1_000_000
_SAFE_SUFFIX = re.compile(r"^\.[A-Za-z0-9]{1,10}$")


@dataclass
class ReceivedUpload:
    """The file written to ``path`` (``filename`` as the client named it) and the text fields."""

    path: Path
    filename: str
    size_bytes: int
    fields: dict[str, str] = field(default_factory=dict)


@dataclass
class _Part:
    name: str = ""
    filename: str | None = None
    headers: dict[str, str] = field(default_factory=dict)
    header_field: bytes = b""
    header_value: bytes = b""
    data: bytearray = field(default_factory=bytearray)


class _Receiver:
    """The parser's callbacks: file bytes are queued for the writer, fields kept in memory."""

    def __init__(self, file_field: str, folder: Path) -> None:
        self.file_field, self.folder = file_field, folder
        self.part = _Part()
        self.fields: dict[str, str] = {}
        self.pending: list[bytes] = []
        self.upload: ReceivedUpload | None = None
        self.error: HTTPException | None = None

    def callbacks(self) -> dict:
        return {"on_part_begin": self._begin, "on_header_field": self._header_field,
                "on_header_value": self._header_value, "on_header_end": self._header_end,
                "on_headers_finished": self._headers_done, "on_part_data": self._data,
                "on_part_end": self._end}

    def _begin(self) -> None:
        self.part = _Part()

    def _header_field(self, data: bytes, start: int, end: int) -> None:
        self.part.header_field += data[start:end]

    def _header_value(self, data: bytes, start: int, end: int) -> None:
        self.part.header_value += data[start:end]

    def _header_end(self) -> None:
        part = self.part
        part.headers[part.header_field.decode("latin-1").lower()] = part.header_value.decode("latin-1")
        part.header_field, part.header_value = b"", b""

    def _headers_done(self) -> None:
        _, options = parse_options_header(self.part.headers.get("content-disposition", ""))
        self.part.name = options.get(b"name", b"").decode("utf-8", "replace")
        filename = options.get(b"filename")
        self.part.filename = None if filename is None else filename.decode("utf-8", "replace")
        if self.part.filename is not None and self.part.name == self.file_field:
            if self.upload is not None:
                self._refuse(422, f"the form has more than one {self.file_field!r} part; send one file")
                return
            self.upload = ReceivedUpload(self.folder / _stored_name(self.part.filename),
                                         self.part.filename, 0)

    def _data(self, data: bytes, start: int, end: int) -> None:
        if self._is_file_part():
            self.pending.append(bytes(data[start:end]))
            return
        self.part.data += data[start:end]
        if len(self.part.data) > MAX_FIELD_BYTES:
            self._refuse(413, f"form field {self.part.name!r} exceeds {MAX_FIELD_BYTES} bytes")

    def _end(self) -> None:
        if not self._is_file_part() and self.part.name:
            self.fields[self.part.name] = self.part.data.decode("utf-8", "replace")

    def _is_file_part(self) -> bool:
        return self.part.filename is not None and self.part.name == self.file_field

    def _refuse(self, status: int, detail: str) -> None:
        self.error = self.error or HTTPException(status, detail)


def _stored_name(client_name: str) -> str:
    """A fresh name for the file on disk, keeping a plain suffix (FFmpeg uses it as a hint)."""
    suffix = Path(client_name.replace("\\", "/")).suffix
    return uuid.uuid4().hex + (suffix.lower() if _SAFE_SUFFIX.match(suffix) else ".bin")


async def receive_upload(request: Request, folder: Path, file_field: str,
                         max_bytes: int) -> ReceivedUpload:
    """Stream a multipart body: the ``file_field`` part to a new file in ``folder``.

    Raises
    ------
    HTTPException
        415 when the body is not multipart/form-data, 413 beyond ``max_bytes`` (the limit
        is in the message), 422 without exactly one file part named ``file_field``.
    """
    content_type, options = parse_options_header(request.headers.get("content-type", ""))
    if content_type != b"multipart/form-data" or b"boundary" not in options:
        raise HTTPException(415, "expected a multipart/form-data body with a boundary "
                                 f"(got content type {content_type.decode('latin-1') or 'none'})")
    folder.mkdir(parents=True, exist_ok=True)
    receiver = _Receiver(file_field, folder)
    parser = MultipartParser(options[b"boundary"], receiver.callbacks())
    handle: BinaryIO | None = None
    total = 0
    try:
        async for chunk in request.stream():
            total += len(chunk)
            if total > max_bytes:
                raise HTTPException(413, f"upload exceeds the limit of {max_bytes} bytes "
                                         f"(VM_MAX_UPLOAD_BYTES={max_bytes})")
            parser.write(chunk)
            if receiver.error is not None:
                raise receiver.error
            handle = await _flush(receiver, handle)
        parser.finalize()
        handle = await _flush(receiver, handle)
    except BaseException:
        if handle is not None:
            handle.close()
        if receiver.upload is not None:
            receiver.upload.path.unlink(missing_ok=True)
        raise
    if handle is not None:
        handle.close()
    if receiver.upload is None:
        raise HTTPException(422, f"the form has no file part named {file_field!r}")
    receiver.upload.path.touch()  # an empty file part still leaves a file to refuse by content
    receiver.upload.fields = receiver.fields
    return receiver.upload


async def _flush(receiver: _Receiver, handle: BinaryIO | None) -> BinaryIO | None:
    """Write the file bytes parsed so far (off the event loop); opens the file the first time."""
    if not receiver.pending or receiver.upload is None:
        return handle
    data, receiver.pending = b"".join(receiver.pending), []
    if handle is None:
        handle = await run_in_threadpool(open, receiver.upload.path, "xb")
    await run_in_threadpool(handle.write, data)
    receiver.upload.size_bytes += len(data)
    return handle
