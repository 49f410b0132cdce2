"""``auxfab serve``: the interactive editor in the browser."""

from __future__ import annotations

import argparse

NAME = "serve"
HELP = "the interactive editor in the browser: edit, see deployability live, optimize, deploy, run, download"
DESCRIPTION = (
    "Serve the editor on http://HOST:PORT/ (localhost by default). Every asset comes from the package, so it "
    "works offline; long work (optimize, tessellate, run) runs in a pool of worker processes. Ctrl-C stops it."
)


def _port(text: str) -> int:
    from .common import plain_number

    if not plain_number(text, integer=True):
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number")
    v = int(text)
    if not 0 <= v <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is out of range; a port runs from 0 to 65535")
    return v


def add_parser(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1; 0.0.0.0 makes the editor reachable by others)")
    p.add_argument("--port", type=_port, default=8765, help="port (default 8765; 0 picks a free one)")
    p.add_argument("--open", action="store_true", help="open the editor in the default web browser")


def run(args: argparse.Namespace) -> int:
    from ..server import serve

    serve(host=args.host, port=args.port, open_browser=args.open)
    return 0
