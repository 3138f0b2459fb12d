"""Reading what a page drew: pixels of a canvas (2D or WebGL), copied onto white in a 2D canvas in the page."""

from __future__ import annotations

PIXELS_JS = """
([selector, targets, tolerance]) => {
  const source = document.querySelector(selector);
  if (!source) return null;
  const w = source.width, h = source.height;
  if (!w || !h) return { width: w, height: h, colours: 0, counts: targets.map(() => 0) };
  const copy = document.createElement("canvas");
  copy.width = w; copy.height = h;
  const ctx = copy.getContext("2d");
  ctx.fillStyle = "#ffffff";  // what a person sees: a transparent canvas shows the white panel behind it
  ctx.fillRect(0, 0, w, h);
  ctx.drawImage(source, 0, 0);
  const data = ctx.getImageData(0, 0, w, h).data;
  const colours = new Set();
  const counts = targets.map(() => 0);
  for (let i = 0; i < data.length; i += 4) {
    const r = data[i], g = data[i + 1], b = data[i + 2];
    if (colours.size < 5000) colours.add((r << 16) | (g << 8) | b);
    for (let k = 0; k < targets.length; k++) {
      const t = targets[k];
      const near = Math.abs(r - t[0]) <= tolerance && Math.abs(g - t[1]) <= tolerance
        && Math.abs(b - t[2]) <= tolerance;
      if (near) counts[k]++;
    }
  }
  return { width: w, height: h, colours: colours.size, counts };
}
"""


def hex_rgb(colour: str) -> list[int]:
    colour = colour.lstrip("#")
    return [int(colour[i : i + 2], 16) for i in (0, 2, 4)]


def over_white(colour: str, alpha: float) -> list[int]:
    """The colour a translucent fill of ``colour`` gives on white."""
    return [round(255 * (1 - alpha) + c * alpha) for c in hex_rgb(colour)]


def pixels(page, selector: str, targets: dict[str, list[int]] | None = None, tolerance: int = 24) -> dict:
    """``{"width", "height", "colours": distinct colours, "counts": {name: pixels near that colour}}``."""
    targets = targets or {}
    result = page.evaluate(PIXELS_JS, [selector, list(targets.values()), tolerance])
    assert result is not None, f"no canvas matches {selector!r}"
    result["counts"] = dict(zip(targets, result["counts"], strict=True))
    return result
