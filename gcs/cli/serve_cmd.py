"""`gcs serve`: the web GCS (mission editor + flight view) on uvicorn.

    gcs serve --sim                     # embedded simulated vehicle
    gcs serve --connect udpin://0.0.0.0:14540
    gcs serve                           # editor only, no vehicle
    gcs serve --connect udpin://127.0.0.1:14540 --signing-key link.key   # signed link
    gcs serve --sim --tiles area.mbtiles        # offline map (or a z/x/y tile directory)
    gcs serve --sim --signing-key link.key   # the embedded simulator, signed with the same key

Prints the address to open, with its access token (like Jupyter). Ctrl-C stops the server
and, through the app's lifespan, the mission runner, the vehicle link and the simulator.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import socket
import sys
from pathlib import Path

from pydantic import ValidationError

from gcs.cli.output import fail

TOKEN_ENV = "GCS_TOKEN"


def register(sub: argparse._SubParsersAction) -> None:
    """Add `gcs serve` to the `gcs` parser."""
    p = sub.add_parser(
        "serve",
        help="run the web GCS (mission editor and flight view)",
        description="Serve the browser GCS. Control endpoints and telemetry need the printed "
        f"token (or --token / ${TOKEN_ENV}).",
    )
    src = p.add_mutually_exclusive_group()
    src.add_argument("--sim", action="store_true",
                     help="start the MAVLink simulator as a child process and fly it")
    src.add_argument("--connect", metavar="URL", default=None,
                     help="MAVLink URL of a vehicle, e.g. udpin://0.0.0.0:14540")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, default=8000, help="TCP port (0: any free port)")
    p.add_argument("--missions", type=Path, default=Path("missions"), metavar="DIR",
                   help="directory of stored missions (default ./missions)")
    p.add_argument("--flights", type=Path, default=None, metavar="DIR",
                   help="every flight's record, .tlog and summary go here and are listed "
                        "for download (default: 'flights' beside --missions; docs/logs.md)")
    p.add_argument("--token", default=None,
                   help=f"access token (default ${TOKEN_ENV}, else a new random one)")
    p.add_argument("--public-telemetry", action="store_true",
                   help="let clients without the token watch telemetry (read only)")
    p.add_argument("--allow-origin", action="append", default=[], metavar="ORIGIN",
                   help="another browser origin allowed on the WebSocket (repeatable)")
    p.add_argument("--allow-host", action="append", default=[], metavar="HOST",
                   help="Host header to accept besides the defaults (repeatable)")
    p.add_argument("--rate", type=float, default=50.0, metavar="HZ",
                   help="guidance loop rate (default 50 Hz; use 10 on a radio)")
    tiles = p.add_mutually_exclusive_group()
    tiles.add_argument("--tiles", type=Path, default=None, metavar="PATH",
                       help="offline map tiles: a z/x/y directory ({z}/{x}/{y}.png) or an "
                       "MBTiles file (default: the metre grid only)")
    tiles.add_argument("--tile-url", default=None, metavar="TEMPLATE",
                       help="a tile server instead, e.g. https://tiles.example/{z}/{x}/{y}.png "
                       "(the page then loads images from that host)")
    p.add_argument("--tile-attribution", default="", metavar="TEXT",
                   help="attribution shown in the map corner (the tiles' licence may need it)")
    from gcs.offboard.signing_proxy import add_signing_argument

    add_signing_argument(p)
    p.set_defaults(func=run_serve)


def signed_sim_flight(key_file: Path):
    """The app's flight factory for `--sim --signing-key FILE`: the embedded simulator gets
    the key (gcs.web.sim_child: it signs, and handles only signed frames) and the app flies
    it through a SigningProxy with the same key."""
    from gcs.web.flight import FlightService

    def make(settings):
        return FlightService(sim=True, loop_rate_hz=settings.loop_rate_hz,
                             sim_args=("--signing-key", str(key_file)),
                             flights_dir=settings.flights_dir)

    return make


def _bind(host: str, port: int) -> socket.socket:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind((host, port))
    sock.listen(128)
    sock.set_inheritable(True)
    return sock


def _map_config(args: argparse.Namespace):  # -> (MapConfig | None, problem | None)
    """The map's tiles from --tiles / --tile-url, or the reason they cannot be used."""
    from gcs.web.tiles import MapConfig, TileSourceError, open_tiles

    if args.tiles is not None:
        try:
            return MapConfig(source=open_tiles(args.tiles),
                             attribution=args.tile_attribution), None
        except TileSourceError as e:
            return None, f"--tiles: {e}"
    if args.tile_url is not None:
        url = args.tile_url
        if not url.startswith(("http://", "https://")) or not all(
                k in url for k in ("{z}", "{x}", "{y}")):
            return None, (f"--tile-url: {url!r} must be an http(s) URL with {{z}}, {{x}} "
                          "and {y}")
        return MapConfig(url_template=url, attribution=args.tile_attribution), None
    return None, None


def run_serve(args: argparse.Namespace) -> int:
    """Handler of `gcs serve`; returns the exit status."""
    import uvicorn

    from gcs.offboard.signing_proxy import signing_link_problem, start_signing_link
    from gcs.web.app import create_app
    from gcs.web.settings import WebSettings

    token = args.token or os.environ.get(TOKEN_ENV) or None
    map_config, problem = _map_config(args)
    if problem is not None:
        loc, msg = problem.split(": ", 1)  # "--tiles: ..." / "--tile-url: ..."
        return fail("serve", loc, msg, json_mode=False)
    signing_proxy = None
    flight_factory = None
    if args.signing_key is not None:
        if not (args.connect or args.sim):
            return fail("serve", "--signing-key", "needs --connect URL or --sim",
                        json_mode=False)
        # --sim: only the key is checked here (the simulator's port is chosen at start)
        problem = signing_link_problem(args.connect or "udpin://127.0.0.1:14540", args.signing_key)
        if problem is not None:
            return fail("serve", "--signing-key", problem, json_mode=False)
        if args.sim:
            flight_factory = signed_sim_flight(args.signing_key)
        else:
            # the key stays in this process: the app (and the browser) see the proxy's URL
            args.connect, signing_proxy = start_signing_link(args.connect, args.signing_key)
    try:
        sock = _bind(args.host, args.port)
    except OSError as e:
        sys.stderr.write(f"gcs serve: cannot listen on {args.host}:{args.port}: {e}\n")
        if signing_proxy is not None:
            signing_proxy.stop()
        return 2
    port = sock.getsockname()[1]
    try:
        settings = WebSettings(
            host=args.host,
            port=port,
            missions_dir=args.missions,
            flights_dir=args.flights or args.missions.parent / "flights",
            public_telemetry=args.public_telemetry,
            allowed_origins=tuple(args.allow_origin),
            allowed_hosts=tuple(args.allow_host),
            connect_url=args.connect,
            sim=args.sim,
            loop_rate_hz=args.rate,
            **({"token": token} if token else {}),
        )
    except ValidationError as e:
        sock.close()
        if signing_proxy is not None:
            signing_proxy.stop()
        for err in e.errors():
            where = ".".join(str(x) for x in err["loc"])
            sys.stderr.write(f"gcs serve: {where}: {err['msg']}\n")
        return 2
    app = (create_app(settings, flight_factory, map_config=map_config) if flight_factory
           else create_app(settings, map_config=map_config))
    config = uvicorn.Config(
        app,
        log_level="info" if args.verbose else "warning",
        access_log=False,  # a ?token= in a WebSocket URL must not end up in a log
        timeout_graceful_shutdown=5,
        ws_ping_interval=10.0,
    )
    server = uvicorn.Server(config)

    vehicle = "simulated vehicle" if args.sim else (args.connect or "no vehicle (editor only)")
    if args.signing_key is not None:
        vehicle += " over a signed MAVLink link"
    print(f"Streamline GCS serving {vehicle}")
    if not settings.binds_loopback:
        print(f"WARNING: listening on {args.host}: other machines can reach this server; "
              "anyone with the token can fly the vehicle.")
    print("Open this address in a browser (it carries the access token):")
    print(f"    {settings.url(with_token=True)}")
    print("Press Ctrl-C to stop.", flush=True)
    try:
        asyncio.run(server.serve(sockets=[sock]))
    except KeyboardInterrupt:
        pass
    finally:
        sock.close()
        if signing_proxy is not None:
            signing_proxy.stop()
    return 0
