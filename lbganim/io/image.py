"""The one image reader and the one set of grey / RGB conversions.

Every command reads pictures through :func:`read_image`, so a file looks the same to
``lbganim image``, ``lbganim video`` and a size map:

* pixels are decoded by OpenCV with ``IMREAD_UNCHANGED`` (8/16-bit, float TIFF, alpha and
  palettes kept; CMYK JPEGs converted to RGB by libjpeg, so K is never taken for alpha);
* the EXIF orientation (JPEG, TIFF, PNG, WebP) is read from the header by Pillow and
  applied here, for every format alike (OpenCV's own rotation only works for JPEG and
  only without ``IMREAD_UNCHANGED``);
* what OpenCV cannot decode (e.g. a GIF's first frame) goes through Pillow;
* the memory a decode needs is estimated from the header and refused with a one-line
  message before any pixel is decoded (:func:`check_memory`).

Arrays come back in RGB(A) channel order, in their stored dtype. The conversions that
follow are the only ones in the package: :func:`to_grey` (float32 grey in [0, 1], what
darkness is made from), :func:`to_rgb_u8` (the frame contract of frame sources) and
:func:`grey_u8` (the 8-bit grey the optical flow takes). All use the Rec. 601 weights
:data:`LUMA`.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import LbganimError
from ..limits import check_memory

#: Rec. 601 luma weights (R, G, B); OpenCV's RGB2GRAY is their fixed-point form.
LUMA = (0.299, 0.587, 0.114)

#: EXIF orientation -> (transpose first?, then flip code for cv2.flip or None)
_ORIENT = {1: (False, None), 2: (False, 1), 3: (False, -1), 4: (False, 0),
           5: (True, None), 6: (True, 1), 7: (True, -1), 8: (True, 0)}


@dataclass(frozen=True)
class Header:
    """What a file's header says: displayed size, channels, bytes per sample, orientation."""

    width: int
    height: int
    channels: int
    sample_bytes: int
    orientation: int = 1

    @property
    def decoded_bytes(self) -> int:
        return self.width * self.height * self.channels * self.sample_bytes


_MODE = {  # Pillow mode -> (channels, bytes per sample) of OpenCV's decode
    "1": (1, 1), "L": (1, 1), "P": (4, 1), "LA": (4, 1), "La": (4, 1), "PA": (4, 1),
    "RGB": (3, 1), "RGBA": (4, 1), "RGBa": (4, 1), "RGBX": (4, 1), "CMYK": (3, 1), "YCbCr": (3, 1),
    "I;16": (1, 2), "I;16B": (1, 2), "I;16L": (1, 2), "I;16N": (1, 2), "I": (1, 4), "F": (1, 4),
}


def read_header(path) -> Header | None:
    """The header of an image file (cheap: nothing decoded), or None if Pillow cannot tell.

    ``width`` and ``height`` are the displayed size, after the EXIF orientation.
    """
    try:
        from PIL import Image

        Image.MAX_IMAGE_PIXELS = None  # the memory check below decides, with a clear message
        with Image.open(path) as im:
            w, h = im.size
            channels, nbytes = _MODE.get(im.mode, (4, 4))
            if im.mode == "RGB" and im.format == "PNG" and im.info.get("bitdepth", 8) == 16:
                nbytes = 2
            try:
                orientation = int(im.getexif().get(0x0112, 1))
            except Exception:  # noqa: BLE001 - a damaged EXIF block means "as stored"
                orientation = 1
    except Exception:  # noqa: BLE001 - any failure just means "not known from the header"
        return None
    if orientation not in _ORIENT:
        orientation = 1
    if _ORIENT[orientation][0]:
        w, h = h, w
    return Header(int(w), int(h), channels, nbytes, orientation)


def check_file(path) -> Path:
    """An existing, non-empty regular file (a shipped sample by name, see
    :mod:`lbganim.io.samples`), or a one-line error naming the problem."""
    from .samples import resolve

    p = Path(resolve(path))
    if not p.exists():
        raise LbganimError(f"input not found: {p}")
    if p.is_dir():
        raise LbganimError(f"input is a directory, not an image: {p}")
    if p.stat().st_size == 0:
        raise LbganimError(f"input file is empty: {p}")
    return p


def read_image(path, *, work_per_pixel: float = 0.0) -> np.ndarray:
    """Decode an image file as an (H, W) or (H, W, C) array in RGB(A) order, stored dtype.

    Parameters
    ----------
    path : str or os.PathLike
    work_per_pixel : float
        Bytes per input pixel that the caller will need on top of the decoded array
        (its conversions and the stippler's tables); included in the memory estimate
        made from the header before decoding.

    Raises
    ------
    LbganimError
        Missing, empty, directory, undecodable, or too large for the memory available.
    """
    import cv2

    p = check_file(path)
    head = read_header(p)
    if head is not None:
        # the decode, OpenCV's BGR->RGB copy, the orientation copy and the caller's work
        need = 3 * head.decoded_bytes + work_per_pixel * head.width * head.height
        check_memory(need, f"{p} ({head.width}x{head.height})")
    try:
        data = np.fromfile(os.fspath(p), dtype=np.uint8)
    except OSError as e:
        raise LbganimError(f"cannot read image {p}: {e.strerror or e}") from None
    img = None
    try:
        img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED)
    except cv2.error:
        img = None
    del data
    if img is None:
        img = _read_with_pillow(p)
    else:
        if img.ndim == 3 and img.shape[2] == 3:
            img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
        elif img.ndim == 3 and img.shape[2] == 4:
            img = cv2.cvtColor(img, cv2.COLOR_BGRA2RGBA)
        if head is not None:
            img = orient(img, head.orientation)
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    return img


def _read_with_pillow(p: Path) -> np.ndarray:
    from PIL import Image, ImageOps

    try:
        with Image.open(p) as im:
            im = ImageOps.exif_transpose(im)
            if im.mode == "CMYK":
                im = im.convert("RGB")
            elif im.mode in ("P", "PA"):
                im = im.convert("RGBA")
            return np.asarray(im)
    except Exception as e:  # noqa: BLE001 - decoders raise many types for undecodable files
        line = str(e).splitlines()[0] if str(e) else "unreadable"
        raise LbganimError(f"cannot read image {p}: {type(e).__name__}: {line}") from None


def orient(img: np.ndarray, orientation: int) -> np.ndarray:
    """Apply an EXIF orientation (1..8) to a stored array: the picture as displayed."""
    import cv2

    transpose, flip = _ORIENT.get(int(orientation), (False, None))
    if transpose:
        img = np.ascontiguousarray(np.swapaxes(img, 0, 1))
    if flip is not None:
        img = cv2.flip(img, flip)
    return img


def sample(name: str = "hopper.jpg") -> Path:
    """Path of a sample picture shipped with the package (``lbganim/samples/``).

    ``hopper.jpg``: official U.S. Navy photograph of Grace Hopper (public domain).
    """
    from importlib.resources import files

    p = Path(str(files("lbganim").joinpath("samples", name)))
    if not p.is_file():
        raise LbganimError(f"sample picture {name} is missing from the installed package ({p})")
    return p


# ---------------------------------------------------------------------------------------
# conversions
# ---------------------------------------------------------------------------------------
def _check_array(a: np.ndarray):
    if a.size == 0 or a.ndim < 2 or a.shape[0] == 0 or a.shape[1] == 0:
        raise LbganimError(f"image has zero size (shape {a.shape})")
    if a.ndim > 3 or (a.ndim == 3 and a.shape[2] not in (1, 2, 3, 4)):
        raise LbganimError(f"unsupported image shape {a.shape} (expected (H, W), (H, W, 1), "
                           "(H, W, 2), (H, W, 3) or (H, W, 4))")


def _unit_float(a: np.ndarray) -> np.ndarray:
    """float32 in [0, 1]: integers scaled by their type's maximum, floats clipped."""
    if a.dtype == bool:
        return a.astype(np.float32)
    if np.issubdtype(a.dtype, np.integer):
        return np.clip(a, 0, None).astype(np.float32) / np.float32(np.iinfo(a.dtype).max)
    if np.issubdtype(a.dtype, np.floating):
        if not np.all(np.isfinite(a)):
            raise LbganimError("image contains NaN or infinite values")
        return np.clip(a.astype(np.float32), 0.0, 1.0)
    raise LbganimError(f"unsupported image dtype {a.dtype}")


def to_grey(img) -> np.ndarray:
    """Grey level in [0, 1] as float32 (H, W) from grey/RGB/RGBA arrays of any dtype.

    Integers are scaled by their type's maximum (8-bit, 16-bit, ...), floats are taken
    as [0, 1] (NaN or inf is an error); alpha is composited over white; colour uses the
    Rec. 601 weights :data:`LUMA`.
    """
    a = np.asarray(img)
    _check_array(a)
    x = _unit_float(a)
    if x.ndim == 2:
        return np.ascontiguousarray(x)
    c = x.shape[2]
    alpha = None
    if c in (2, 4):
        alpha = x[..., -1]
        x = x[..., :-1]
    if x.shape[2] == 3:
        g = LUMA[0] * x[..., 0] + LUMA[1] * x[..., 1] + LUMA[2] * x[..., 2]
    else:
        g = x[..., 0]
    if alpha is not None:
        g = alpha * g + (1.0 - alpha)
    return np.ascontiguousarray(np.clip(g, 0.0, 1.0), dtype=np.float32)


def to_rgb(img) -> np.ndarray:
    """float64 (H, W, 3) sRGB in [0, 1] from grey/RGB/RGBA arrays of any dtype: the same
    scaling and checks as :func:`to_grey`, grey replicated, alpha composited over white."""
    a = np.asarray(img)
    _check_array(a)
    x = _unit_float(a).astype(np.float64)
    if x.ndim == 2:
        x = x[..., None]
    if x.shape[2] in (2, 4):
        alpha = x[..., -1:]
        x = x[..., :-1] * alpha + (1.0 - alpha)
    if x.shape[2] == 1:
        x = np.repeat(x, 3, axis=2)
    return x


def to_rgb_u8(image) -> np.ndarray:
    """Any decoded picture as a C-contiguous ``uint8`` (H, W, 3) RGB array.

    Grey is replicated; alpha is composited over white (``c·a + (1 − a)`` in [0, 1]
    values of the stored encoding); integers are scaled by their type's maximum, floats
    taken as [0, 1] and clipped (NaN or inf is an error, as for :func:`to_grey`);
    rounding is to nearest. A C-contiguous uint8 RGB input is returned as is (no copy).
    """
    import cv2

    a = np.asarray(image)
    _check_array(a)
    if a.ndim == 3 and a.shape[2] == 1:
        a = a[:, :, 0]
    channels = 1 if a.ndim == 2 else a.shape[2]
    if a.dtype == np.uint8 and channels in (1, 3):
        if channels == 1:
            return cv2.cvtColor(np.ascontiguousarray(a), cv2.COLOR_GRAY2RGB)
        return np.ascontiguousarray(a)
    f = _unit_float(a)
    if channels in (2, 4):
        alpha = f[..., -1:]
        f = f[..., :-1] * alpha + (1.0 - alpha)
        channels -= 1
    if f.ndim == 3 and channels == 1:
        f = f[..., 0]
    out = np.rint(f * np.float32(255.0)).astype(np.uint8)
    if out.ndim == 2:
        out = cv2.cvtColor(out, cv2.COLOR_GRAY2RGB)
    return np.ascontiguousarray(out)


def grey_u8(frame) -> np.ndarray:
    """8-bit grey (H, W) of a frame: the optical flow's input and the darkness table's index.

    uint8 RGB goes through OpenCV's RGB2GRAY (the fixed-point form of :data:`LUMA`, and
    fast); anything else through :func:`to_grey`, rounded to nearest.
    """
    a = np.asarray(frame)
    if a.dtype == np.uint8 and a.ndim == 3 and a.shape[2] == 3:
        import cv2

        return cv2.cvtColor(a, cv2.COLOR_RGB2GRAY)
    if a.dtype == np.uint8 and a.ndim == 2:
        return np.ascontiguousarray(a)
    return (to_grey(a) * 255.0 + 0.5).astype(np.uint8)
