"""``ernie-rws play``: watch gaits walk in the browser, live or as one offline HTML file."""

from __future__ import annotations

import signal
import threading

from ..result import load_gait


def register(sub) -> None:
    p = sub.add_parser("play", help="play gait files in the browser (meshcat), or write an offline HTML playback")
    p.add_argument("gaits", nargs="+", metavar="GAIT.npz", help="gait files; several are shown side by side")
    p.add_argument("--steps", type=int, default=4, help="half steps to walk, legs swapped each step (default 4)")
    p.add_argument("--speed-factor", type=float, default=1.0, help="playback speed, 1 = real time (default 1)")
    p.add_argument("--label", action="append", default=None, metavar="TEXT",
                   help="label of each gait, in order (default: robot, mass and cost of transport)")
    p.add_argument("--repeat", type=int, default=1, metavar="N", help="play the walk N times over (default 1)")
    p.add_argument("--html", default=None, metavar="OUT.html", help="write a self-contained HTML file and exit")
    p.add_argument("--open", action="store_true", help="open the live viewer in the default web browser")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..playback import play_gaits, write_html

    results = [load_gait(path) for path in args.gaits]
    if args.html is not None:
        path = write_html(results, args.html, steps=args.steps, speed_factor=args.speed_factor, labels=args.label,
                          repetitions=args.repeat)
        print(f"wrote {path} ({len(results)} gait{'s' if len(results) > 1 else ''}, {args.steps} steps); open it in any browser")
        return 0
    vis, _ = play_gaits(results, steps=args.steps, speed_factor=args.speed_factor, labels=args.label, open=args.open,
                        repetitions=args.repeat)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):  # before the prompt, so that a Ctrl-C right after it stops cleanly
        signal.signal(sig, lambda *_: stop.set())
    print("serving on 127.0.0.1 only; press Ctrl-C to stop", flush=True)
    stop.wait()
    vis.close()
    print("stopped")
    return 0
