"""Screenshot of the Rerun viewer on one recording, with no display: for doc/img/.

Starts the `rerun` viewer of this venv in headless mode on FILE.rrd, waits for it to load and
draw, and asks it over gRPC for a screenshot. The viewer needs a Vulkan adapter; on a machine
without a GPU, Mesa's lavapipe (software) does: give its ICD file in VK_ICD_FILENAMES. How
doc/img/rerun-cuboid-expert.png was made is in doc/rerun.md.

    .runtime/rerun/venv/bin/python src/rerun/screenshot.py FILE.rrd OUT.png
"""

import argparse
import os
import subprocess
import sys
import time


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("rrd")
    ap.add_argument("png")
    ap.add_argument("--port", type=int, default=9877, help="the viewer's gRPC port")
    ap.add_argument("--size", default="1600x1000", help="window size in points")
    ap.add_argument("--wait-s", type=float, default=20.0, help="time to load and draw before the shot")
    args = ap.parse_args()
    from rerun.experimental import ViewerClient

    import rerun_cli

    # The viewer binary itself: the venv's `rerun` script starts it as a child, which would
    # outlive a terminated script.
    viewer = os.path.join(os.path.dirname(rerun_cli.__file__), "rerun")
    cmd = [viewer, "--headless", "--port", str(args.port), "--window-size", args.size, args.rrd]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(args.wait_s)
        if proc.poll() is not None:
            sys.exit(f"error: the viewer ended early: {proc.stderr.read()[-2000:]}")
        client = ViewerClient.connect(f"rerun+http://127.0.0.1:{args.port}/proxy")
        client.save_screenshot(os.path.abspath(args.png))
        for _ in range(100):
            if os.path.exists(args.png) and os.path.getsize(args.png) > 0:
                break
            time.sleep(0.2)
        else:
            sys.exit(f"error: no screenshot at {args.png}")
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    print(args.png)


if __name__ == "__main__":
    main()
