"""Camera image sizes at a scale of the benchmark's: the image-size option (`mgu demos --image-scale`)."""

from __future__ import annotations

from kitchen_sim import constants as C

MAX_IMAGE_SCALE = 4.0  # `camera_shapes`: beyond 192x256 a software renderer and a CPU trainer crawl


def camera_shapes(image_scale: float = 1.0) -> dict[str, tuple[int, int]]:
    """The (height, width) of each camera at `image_scale` times the benchmark's `C.CAMERA_SHAPES`.

    The field of view stays the same: a larger image sees the same scene in more pixels. 1 is the
    benchmark (the paper's 48x48 and 48x64); other scales are an option of their own.

    Raises:
        ValueError: `image_scale` is not in (0, MAX_IMAGE_SCALE], or a scaled side is not a whole,
            even number of pixels (of at least 8; even, as video encoders of 4:2:0 colour need).
    """
    scale = float(image_scale)
    if not 0 < scale <= MAX_IMAGE_SCALE:
        raise ValueError(f"image scale must be in (0, {MAX_IMAGE_SCALE:g}], got {image_scale}")
    shapes = {cam: (h * scale, w * scale) for cam, (h, w) in C.CAMERA_SHAPES.items()}
    if any(side != round(side) or side % 2 or side < 8 for shape in shapes.values() for side in shape):
        raise ValueError(f"image scale {image_scale} gives sizes that are not whole, even pixels of at least 8 "
                         f"({', '.join(f'{c} {h:g}x{w:g}' for c, (h, w) in shapes.items())}); "
                         "use one that keeps 48 and 64 whole, e.g. 0.5, 1.5 or 2")
    return {cam: (round(h), round(w)) for cam, (h, w) in shapes.items()}


def image_scale_of(shapes: dict[str, tuple[int, int]]) -> float:
    """The inverse of `camera_shapes`: the scale of (height, width) per camera, for any of the
    kitchen's cameras (a policy may use some of them).

    Raises:
        ValueError: `shapes` is empty, names a camera the kitchen lacks, or is not
            `C.CAMERA_SHAPES` at one scale.
    """
    unknown = [cam for cam in shapes if cam not in C.CAMERAS]
    if not shapes or unknown:
        raise ValueError(f"image shapes must be of the kitchen's cameras {', '.join(C.CAMERAS)}, got {list(shapes)}")
    first = next(iter(shapes))
    scale = shapes[first][0] / C.CAMERA_SHAPES[first][0]
    try:
        scaled = camera_shapes(scale)
        same = all(scaled[cam] == tuple(int(x) for x in shape) for cam, shape in shapes.items())
    except ValueError:
        same = False
    if not same:
        raise ValueError(f"image shapes {dict(shapes)} are not the kitchen's {C.CAMERA_SHAPES} at one scale")
    return scale
