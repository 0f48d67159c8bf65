#!/usr/bin/env python3
"""ridgeline-head's web page in a real headless browser (Debian's chromium).

Starts ridgeline-head on the simulator with --http 127.0.0.1:0, lets one chromium run load the
page with ?frames=3 (--screenshot and --dump-dom, a virtual-time budget, 30 s at most, up to three attempts), and checks the result
by its pixels and its DOM:
  - a profile was drawn, and the trace's colour fills a line's worth of pixels inside the plot
    area (the rectangle the page reports in <body data-plot-rect>), almost none outside it;
  - the colour bar (data-bar-rect) shows the scale's two ends (viridis' first and last colours)
    at its ends, and the depth map shows both too (its lowest and highest cells);
  - the bar's labels are the last scan's height range from /api/scan, in mm;
  - the health numbers in the page are nonzero (frames captured, profiles sent).
The PNG is decoded here (zlib, the PNG filters) so the check needs nothing but python3.

usage: web_page_test.py HEAD_BINARY WORK_DIR [--keep-screenshot PATH]
Exit 0 pass, 1 fail, 77 skip (no chromium; a failure instead when CI=true).
"""
import json
import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import time
import urllib.request
import zlib

TRACE = (228, 0, 43)          # app.js TRACE
LOW, HIGH = (68, 1, 84), (253, 231, 37)  # viridis' ends (matplotlib's table)


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def read_png(path):
    """An 8-bit RGB or RGBA, non-interlaced PNG: (width, height, rows of (r, g, b) tuples)."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        fail(path + ": not a PNG")
    pos, idat, width = 8, b"", 0
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        pos += 12 + n
        if kind == b"IHDR":
            width, height, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if depth != 8 or ctype not in (2, 6) or interlace != 0:
                fail("unexpected PNG format: depth %d colour type %d interlace %d" % (depth, ctype, interlace))
            bpp = 3 if ctype == 2 else 4
        elif kind == b"IDAT":
            idat += body
        elif kind == b"IEND":
            break
    raw = zlib.decompress(idat)
    stride = width * bpp
    rows, prev = [], bytearray(stride)
    for y in range(height):
        ft = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if ft == 1:
                line[i] = (line[i] + a) & 255
            elif ft == 2:
                line[i] = (line[i] + b) & 255
            elif ft == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif ft == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else (b if pb <= pc else c))) & 255
        rows.append([tuple(line[x * bpp:x * bpp + 3]) for x in range(width)])
        prev = line
    return width, height, rows


def near(p, q, tol):
    return abs(p[0] - q[0]) <= tol and abs(p[1] - q[1]) <= tol and abs(p[2] - q[2]) <= tol


def count(rows, rect, colour, tol):
    x, y, w, h = rect
    return sum(1 for r in rows[y:y + h] for p in r[x:x + w] if near(p, colour, tol))


def main():
    if len(sys.argv) < 3:
        print(__doc__)
        return 2
    head, work = sys.argv[1], sys.argv[2]
    keep = sys.argv[4] if len(sys.argv) >= 5 and sys.argv[3] == "--keep-screenshot" else None
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        if os.environ.get("CI") == "true":
            fail("chromium is not installed (scripts/setup-deps --with web)")
        print("SKIP: no chromium (scripts/setup-deps --with web)")
        return 77
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    ready = os.path.join(work, "ready")
    err = open(os.path.join(work, "head.stderr"), "w")
    proc = subprocess.Popen([head, "--source", "sim", "--sim-prerender", "1", "--quiet", "1", "--period-us", "5000",
                             "--http", "127.0.0.1:0", "--ready-file", ready], stdout=subprocess.DEVNULL, stderr=err)
    try:
        port = None
        end = time.monotonic() + 30
        while time.monotonic() < end and port is None:
            if proc.poll() is not None:
                fail("the head exited with %d before it was ready" % proc.returncode)
            if os.path.exists(ready):
                m = re.search(r"^http_port=(\d+)$", open(ready).read(), re.M)
                port = int(m.group(1)) if m else None
            time.sleep(0.05)
        if port is None:
            fail("the head did not write http_port to its ready file")
        base = "http://127.0.0.1:%d" % port
        # The page draws a map once a scan has ended: wait for the first (simulated: ~0.6 s).
        end = time.monotonic() + 30
        while json.load(urllib.request.urlopen(base + "/api/scan"))["scan_id"] is None:
            if time.monotonic() > end:
                fail("no scan completed within 30 s")
            time.sleep(0.1)
        shot = os.path.join(work, "page.png")
        # ?frames=3: the page polls the settings, health and scan once and three profiles one after
        # the other, then sets data-done and starts no timer (with the page's live timers a
        # headless chromium here hung about one run in three; without them about one in ten still
        # does, on a machine loaded 8x: hence the retries). 1 s of virtual time has it all answered
        # and drawn. Nothing but the head is reached.
        args = [chromium, "--headless", "--disable-gpu", "--no-sandbox", "--hide-scrollbars", "--no-first-run",
                "--no-default-browser-check", "--disable-extensions", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--window-size=1280,900",
                "--virtual-time-budget=1000", "--screenshot=" + shot, "--dump-dom", base + "/?frames=3"]
        run = None
        for attempt in (1, 2, 3):
            # Once in a while a headless chromium never finishes: a fresh one is given the same
            # bounded time (a run takes 3-17 s here, the slowest on a machine loaded 8x).
            t0 = time.monotonic()
            try:
                run = subprocess.run(args + ["--user-data-dir=" + os.path.join(work, "profile%d" % attempt)],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=30)
                break
            except subprocess.TimeoutExpired:
                print("chromium attempt %d: no result within 30 s" % attempt)
        if run is None:
            fail("chromium did not finish within 30 s, three times")
        seconds = time.monotonic() - t0
        print("chromium: %.1f s (exit %d)" % (seconds, run.returncode))
        if run.returncode != 0 or not os.path.exists(shot):
            fail("chromium failed: " + run.stderr.decode(errors="replace")[-2000:])
        dom = run.stdout.decode(errors="replace")
        scan = json.load(urllib.request.urlopen(base + "/api/scan"))
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            rc = proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            rc = -1
        err.close()
    if rc != 0:
        fail("the head exited with %d after SIGTERM" % rc)

    body = re.search(r"<body([^>]*)>", dom)
    if body is None:
        fail("no <body> in the DOM")
    attrs = dict(re.findall(r'data-([a-z-]+)="([^"]*)"', body.group(1)))
    if attrs.get("done") != "1":
        fail("the page did not finish its polls (no data-done): %r" % attrs)
    if int(attrs.get("profiles", "0")) < 1:
        fail("no profile was drawn (data-profiles %r)" % attrs.get("profiles"))
    print("profiles drawn: %s of 3 polls" % attrs["profiles"])
    if "map-scan" not in attrs or "bar-rect" not in attrs or "map-rect" not in attrs:
        fail("the depth map or its colour bar was not drawn: %r" % attrs)
    width, height, rows = read_png(shot)
    plot = [int(v) for v in attrs["plot-rect"].split(",")]
    bar = [int(v) for v in attrs["bar-rect"].split(",")]
    print("screenshot %d x %d, plot area %s, colour bar %s" % (width, height, plot, bar))

    # The trace: at least half the plot's width in its colour inside, and almost all of it there.
    inside = count(rows, plot, TRACE, 40)
    total = count(rows, (0, 0, width, height), TRACE, 40)
    print("trace pixels: %d inside the plot, %d in all" % (inside, total))
    if inside < plot[2] // 2:
        fail("the profile trace is missing from the plot area: %d pixels of its colour" % inside)
    if inside < 0.95 * total:
        fail("the trace's colour is outside the plot area: %d of %d pixels" % (total - inside, total))

    # The colour bar: its top rows are the scale's high end, its bottom rows the low end.
    x, y, w, h = bar
    top = count(rows, (x, y, w, 3), HIGH, 12)
    bottom = count(rows, (x, y + h - 3, w, 3), LOW, 12)
    print("colour bar: %d of %d top pixels high-end, %d of %d bottom pixels low-end" % (top, 3 * w, bottom, 3 * w))
    if top < 2 * w or bottom < 2 * w:
        fail("the colour bar does not show both ends of the scale")
    # The map holds its lowest and highest cells, so both ends appear in it too.
    map_rect = [int(v) for v in attrs["map-rect"].split(",")]
    lo, hi = count(rows, map_rect, LOW, 12), count(rows, map_rect, HIGH, 12)
    print("map: %d low-end and %d high-end pixels" % (lo, hi))
    if lo < 1 or hi < 1:
        fail("the depth map does not show both ends of its scale")

    # The bar's labels: the height range of the scan the page drew, "%.3f mm". /api/scan asked
    # afterwards may hold a later scan: the same replayed frames, but on a loaded machine a scan
    # that lost frames measures slightly differently, so the same scan must match exactly and
    # another within 0.05 mm.
    labels = {}
    for k in ("max", "min"):
        m = re.search(r'id="bar-%s"[^>]*>(-?\d+\.\d{3}) mm<' % k, dom)
        if m is None:
            fail("the colour bar's %s label is not a number in mm" % k)
        labels[k] = float(m.group(1))
    tol = 0.0005 if int(attrs["map-scan"]) == scan["scan_id"] else 0.05
    if abs(labels["max"] - scan["z_max_mm"]) > tol or abs(labels["min"] - scan["z_min_mm"]) > tol or \
            labels["max"] <= labels["min"]:
        fail("colour bar labels %.3f / %.3f mm, /api/scan's range %.3f / %.3f mm" %
             (labels["max"], labels["min"], scan["z_max_mm"], scan["z_min_mm"]))
    print("colour bar labels %.3f / %.3f mm (scan %s; /api/scan's %d)" % (labels["max"], labels["min"],
                                                                         attrs["map-scan"], scan["scan_id"]))

    # Health: numbers, nonzero.
    for key in ("frames_captured", "profiles_sent"):
        m = re.search(r'id="health-%s"[^>]*>(\d+)<' % key, dom)
        if m is None or int(m.group(1)) <= 0:
            fail("health %s is not a nonzero number in the page (%r)" % (key, m and m.group(1)))
    if keep:
        shutil.copyfile(shot, keep)
    print("PASS")
    return 0


if __name__ == "__main__":
    sys.exit(main())
