"""Benchmark: what the GUI costs the simulation, and how often updates reach the browser.

For the hanging net at 100 x 100, the QuadMesher pavilion at 0.4 m and at 0.1 m (about
5,000 quads) and a 30 x 30 net that keeps swinging, in the same run:

- baseline: the session's simulation thread with no viewer (headless speed);
- GUI attached: the same with the viewer sending frames (and, with ``--browser``, a
  headless chromium connected that renders them; software WebGL shares this machine's
  cores with the simulation, which a user's GPU would not);

printing steps per second, the ratio to the baseline, frames sent per second and, with a
browser, updates applied per second in the page (how often the drawn bodies' positions
change in the client's three.js scene, polled every 5 ms).

Each case alternates headless and attached measurements (``--repeats``) and prints the
medians, with the spread of the per-round ratios.

    python benchmarks/view.py [--seconds 5] [--repeats 3] [--browser] [--small]
                              [--cases pavilion-fine]
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

from zora.apps.catalog import build_model
from zora.view.session import Session

CHROMIUM = "/usr/bin/chromium"
VIEW = (1280, 800)  # browser viewport (px); --small uses 400 x 300
# counts, in the page, how often the biggest batch of marks (the bodies) changes
COUNTER = """
window.__zoraScenes = []; window.__zoraUpdates = 0;
window.__THREE_DEVTOOLS__ = new EventTarget();
window.__THREE_DEVTOOLS__.addEventListener('observe', e => {
  if (e.detail && e.detail.isScene) window.__zoraScenes.push(e.detail); });
let last = null;
setInterval(() => {
  let sum = 0, best = null;
  for (const s of window.__zoraScenes) s.traverse(o => {  // the biggest batch of marks
    if (o.isInstancedMesh && (!best || (o._instancesCount ?? o.count) >
                              (best._instancesCount ?? best.count))) best = o;
  });
  if (best) {
    const t = best.matricesTexture;  // three.ez InstancedMesh2 keeps matrices in a texture
    const m = t && t.image && t.image.data ? t.image.data : best.instanceMatrix.array;
    for (let i = 14; i < m.length; i += 16 * 37) sum += m[i];  // z of every 37th
  }
  if (last !== null && sum !== last) window.__zoraUpdates += 1;
  last = sum;
}, 5);
window.__zoraPaints = 0;
const paint = () => { window.__zoraPaints += 1; requestAnimationFrame(paint); };
requestAnimationFrame(paint);
"""
ARGS = ["--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--no-sandbox",
        "--disable-background-networking"]


def speed(session: Session, seconds: float) -> float:
    """Steps per second the session's thread reaches over ``seconds``."""
    session.play()
    time.sleep(1.0)  # settle into the loop
    n0, t0 = session.steps_taken, time.perf_counter()
    time.sleep(seconds)
    rate = (session.steps_taken - n0) / (time.perf_counter() - t0)
    session.pause()
    return rate


LIGHTING = "studio"  # the viewer's lighting (--lighting)


def attached_round(session: Session, seconds: float, browser: Any) -> dict[str, float]:
    """One measurement with a viewer (and, with ``browser``, a page) attached."""
    from zora.view.viewer import Viewer

    viewer = Viewer(session, port=0, lighting=LIGHTING)
    page = None
    try:
        if browser is not None:
            page = browser.new_page(viewport={"width": VIEW[0], "height": VIEW[1]})
            page.add_init_script(COUNTER)
            page.goto(viewer.url)
            page.wait_for_selector("canvas", timeout=60_000)
            time.sleep(3)
        updates = page.evaluate("window.__zoraUpdates") if page else 0
        paints = page.evaluate("window.__zoraPaints") if page else 0
        f0, c0, t0 = viewer.frames, viewer.frames_changed, time.perf_counter()
        rate = speed(session, seconds)
        wall = time.perf_counter() - t0
        out = {"rate": rate, "fps": (viewer.frames - f0) / wall,
               "changed": (viewer.frames_changed - c0) / wall,
               "ms": viewer.frame_seconds / max(viewer.frames, 1) * 1000,
               "updates": (page.evaluate("window.__zoraUpdates") - updates) / wall
               if page else 0.0,
               "paints": (page.evaluate("window.__zoraPaints") - paints) / wall
               if page else 0.0}
    finally:
        if page is not None:
            page.close()
        viewer.close()
    return out


def measure(spec: str, overrides: dict[str, str], warm: int, seconds: float,
            browser: Any, steps_per_frame: int, repeats: int) -> None:
    """Alternate headless and attached runs ``repeats`` times; print the medians (a
    2-core machine's speed drifts by a third between two runs of the same thing)."""
    _, model = build_model(spec, overrides)
    model.run(warm)  # compile the kernels and get past the start
    session = Session(model, paused=True, steps_per_frame=steps_per_frame)
    session.start()
    headless, attached = [], []
    try:
        for _ in range(repeats):
            headless.append(speed(session, seconds))
            attached.append(attached_round(session, seconds, browser))
    finally:
        session.close()
    h = statistics.median(headless)
    a = statistics.median(r["rate"] for r in attached)
    med = {k: statistics.median(r[k] for r in attached) for k in attached[0]}
    bodies = model.world.bodies.n
    extra = (f", browser applied {med['updates']:5.1f} updates/s and painted "
             f"{med['paints']:5.1f} frames/s" if browser is not None else "")
    ratios = sorted(r["rate"] / x for r, x in zip(attached, headless, strict=True))
    print(f"{spec} {overrides or ''} ({bodies} bodies), median of {repeats}: headless "
          f"{h:7.1f} steps/s, GUI attached {a:7.1f} steps/s, ratio {a / h:.2f} "
          f"(cost {100 * (1 - a / h):4.1f} %; rounds {ratios[0]:.2f}-{ratios[-1]:.2f}); "
          f"frames {med['fps']:5.1f}/s ({med['changed']:4.1f}/s with a visible change "
          f"sent), {med['ms']:5.1f} ms each{extra}", flush=True)


# name: (model, parameters, steps run first, steps per frame)
CASES = {
    "net100": ("hanging-net", {"rows": "100", "cols": "100"}, 200, 10),
    "pavilion": ("quadmesher", {}, 1500, 5),
    # the pavilion at 0.1 m edges, full size (about 5,000 quads) and aligning
    "pavilion-fine": ("quadmesher", {"edge_length": "0.1"}, 4000, 5),
    # a smaller net that keeps swinging: software WebGL can paint it, so the page's update
    # rate shows what reaches the browser (the settled pavilion hardly moves)
    "net30": ("hanging-net", {"rows": "30", "cols": "30", "drag": "0.0"}, 50, 2),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="per measurement")
    parser.add_argument("--repeats", type=int, default=3,
                        help="headless and attached measurements, alternated")
    parser.add_argument("--browser", action="store_true",
                        help="connect a headless chromium (software WebGL) as the client")
    parser.add_argument("--small", action="store_true",
                        help="a 400 x 300 viewport, so software WebGL paints faster")
    parser.add_argument("--lighting", default="studio", choices=("studio", "plain"),
                        help="the viewer's lighting (plain: for software WebGL)")
    parser.add_argument("--cases", default=",".join(CASES),
                        help="comma-separated, of: " + ", ".join(CASES))
    args = parser.parse_args()
    global VIEW, LIGHTING
    LIGHTING = args.lighting
    if args.small:
        VIEW = (400, 300)
    names = args.cases.split(",")
    for name in names:
        if name not in CASES:
            parser.error(f"--cases: unknown case {name!r}; expected some of {', '.join(CASES)}")
    pw = chrome = None
    try:
        if args.browser:
            from playwright.sync_api import sync_playwright

            pw = sync_playwright().start()
            chrome = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        for name in names:
            spec, overrides, warm, per_frame = CASES[name]
            measure(spec, overrides, warm, args.seconds, chrome, per_frame,
                    max(1, args.repeats))
    finally:
        if chrome is not None:
            chrome.close()
        if pw is not None:
            pw.stop()

if __name__ == "__main__":
    main()
