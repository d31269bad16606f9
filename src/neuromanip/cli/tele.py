"""The ``neuromanip tele`` commands (seed 002, section 8: local simulation or TCP/IP)::

    neuromanip tele --local --scale quick --out DIR     the reproduce sessions (demo glove)
    neuromanip tele --local --scenario FILE --out DIR   replay a glove CSV headless, results.json
    neuromanip tele --local                             server + browser viewer in one process
    neuromanip tele serve --host 127.0.0.1 --port P     the slave server (off loopback:
        --token T --tls-cert CERT.pem --tls-key KEY.pem)
    neuromanip tele view --connect HOST:P               the browser viewer of a remote server
    neuromanip tele demo-scenario FILE                  write the scripted operator session

Only light modules are imported here (the configurations and their help texts); the
server, the simulator, torch and the viewer are imported inside the commands.
"""

from __future__ import annotations

import contextlib
import dataclasses
import time
from pathlib import Path
from typing import Annotated, Any

import typer

from neuromanip.cli.common import (
    SCALE_HELP,
    ScaleChoice,
    command_app,
    progress_printer,
    user_errors,
)
from neuromanip.config import at_scale, doc_of
from neuromanip.errors import UserError
from neuromanip.studies.tele.config import TeleStudyConfig
from neuromanip.tele.config import (
    PWMAdapterConfig,
    ServerConfig,
    SlaveConfig,
    check_controller_kind,
    check_feedback_kind,
    is_loopback,
)

TOKEN_ENV = "NEUROMANIP_TELE_TOKEN"

ControllerOption = Annotated[
    str, typer.Option(help="the slave's controller: " + doc_of(SlaveConfig, "controller"))
]
ControllerStateOption = Annotated[
    Path | None,
    typer.Option(help=doc_of(SlaveConfig, "controller_state") + " (with --controller pwm)"),
]
MoveIntervalOption = Annotated[
    float, typer.Option(help=doc_of(PWMAdapterConfig, "min_interval_s") + " (--controller pwm)")
]
FeedbackOption = Annotated[
    str,
    typer.Option(
        help="the controller's measured angles: " + doc_of(SlaveConfig, "feedback")
        + "; the camera needs headless GL (MUJOCO_GL=egl), without it the truth is used "
        "and the status says so"
    ),
]  # fmt: skip


def _one_torch_thread() -> None:
    """The PWM controller's networks are tiny: one intra-op thread is faster than two,
    and much faster on a busy machine (ARCHITECTURE.md, "One thread")."""
    import torch

    torch.set_num_threads(1)


def _check_viewer_host(host: str, public: bool) -> None:
    if not is_loopback(host) and not public:
        raise UserError(
            f"--viewer-host {host!r} is not loopback: the browser viewer has no login and "
            "anyone reaching it can command the hand; add --viewer-public to accept that"
        )


def _state_path(path: Path | None) -> str | None:
    """``--controller-state`` as a string, checked to be a file now (one clear line)."""
    if path is None:
        return None
    if not path.is_file():
        raise UserError(f"--controller-state {str(path)!r} does not exist or is not a file")
    return str(path)


def _wait(duration_s: float) -> None:
    """Block for ``duration_s`` (0: until Ctrl-C)."""
    with contextlib.suppress(KeyboardInterrupt):
        if duration_s > 0:
            time.sleep(duration_s)
        else:
            while True:
                time.sleep(3600)


def _study_config(
    ctx: typer.Context,
    scale: ScaleChoice | None,
    scenario: Path | None,
    publish_hz: float,
    controller: str,
    controller_state: Path | None,
    feedback: str,
    min_move_interval_s: float,
) -> TeleStudyConfig:
    """The study of ``--scale`` (the reproduce sessions) or, without it, of one session
    ``<controller>_<feedback>``; ``--controller``/``--feedback`` given with ``--scale``
    replace its sessions by that one; ``--scenario`` replaces the demo session."""
    check_controller_kind(controller)
    check_feedback_kind(feedback)
    base = at_scale(TeleStudyConfig, scale.value) if scale is not None else TeleStudyConfig()
    # by name: typer ships its own copy of click, whose ParameterSource is another enum
    # than click.core's (comparing members across the two is always unequal)
    chosen = any(
        getattr(ctx.get_parameter_source(name), "name", "DEFAULT") != "DEFAULT"
        for name in ("controller", "feedback")
    )
    keep = scale is not None and not chosen
    return dataclasses.replace(
        base,
        sessions=base.sessions if keep else (f"{controller}_{feedback}",),
        scenario=str(scenario) if scenario is not None else None,
        publish_hz=publish_hz,
        controller_state=_state_path(controller_state),
        min_move_interval_s=min_move_interval_s,
    )


def _session_line(name: str, results: dict[str, Any]) -> str:
    """One line of a session's headline numbers (``–`` where one was not measured)."""

    def num(key: str, fmt: str) -> str:
        value = results.get(f"{name}.{key}")
        return "–" if value is None else format(value, fmt)

    return (
        f"{name}: {results.get(f'{name}.controller')}, feedback "
        f"{results.get(f'{name}.feedback')}: tracking RMSE {num('tracking_rmse_deg', '.2f')} "
        f"deg, latency p50 {num('latency_ms_p50', '.2f')} ms p99 "
        f"{num('latency_ms_p99', '.2f')} ms, {num('update_hz', '.1f')} states/s"
    )


def tele_main(
    ctx: typer.Context,
    local: Annotated[
        bool, typer.Option(help="full local simulation: server (and viewer) in this process")
    ] = False,
    scenario: Annotated[
        Path | None,
        typer.Option(help="glove CSV to replay headless (see docs/telemanipulation.md)"),
    ] = None,
    scale: Annotated[
        ScaleChoice | None,
        typer.Option(
            help="replay the demo sessions of a scale (with --local, --out): " + SCALE_HELP
        ),
    ] = None,
    out: Annotated[Path | None, typer.Option(help="run folder for --scenario or --scale")] = None,
    resume: Annotated[
        bool, typer.Option(help="continue (or reuse) the run in --out of the same options")
    ] = False,
    force: Annotated[bool, typer.Option(help="overwrite a finished run in --out")] = False,
    quiet: Annotated[bool, typer.Option(help="no progress lines on stderr")] = False,
    publish_hz: Annotated[
        float, typer.Option(help=doc_of(ServerConfig, "publish_hz"))
    ] = ServerConfig.publish_hz,
    camera_hz: Annotated[float, typer.Option(help=doc_of(SlaveConfig, "camera_hz"))] = 2.0,
    viewer_host: Annotated[str, typer.Option(help="address of the browser viewer")] = "127.0.0.1",
    viewer_port: Annotated[int, typer.Option(help="port of the browser viewer")] = 8080,
    viewer_public: Annotated[
        bool, typer.Option(help="allow a non-loopback --viewer-host (it has no login)")
    ] = False,
    duration_s: Annotated[
        float, typer.Option(help="stop the interactive mode after this long (0: at Ctrl-C)")
    ] = 0.0,
    plain_lighting: Annotated[
        bool, typer.Option(help="no environment map: fast under software WebGL")
    ] = False,
    show_arm: Annotated[bool, typer.Option(help="also show the planar reaching arm")] = False,
    show_grasp: Annotated[
        bool, typer.Option(help="also show the grasp hand of seed 000 (curl slider)")
    ] = False,
    controller: ControllerOption = SlaveConfig.controller,
    controller_state: ControllerStateOption = None,
    feedback: FeedbackOption = SlaveConfig.feedback,
    min_move_interval_s: MoveIntervalOption = PWMAdapterConfig.min_interval_s,
) -> None:
    """Telemanipulation: `--local [--scale S | --scenario FILE] --out DIR` replays scripted
    sessions headless; `--local` alone opens the browser viewer; or a subcommand."""
    if ctx.invoked_subcommand is not None:
        return
    if not local:
        typer.echo(ctx.get_help())
        raise typer.Exit(0 if scenario is None and out is None and scale is None else 2)
    _one_torch_thread()
    with user_errors():
        if scenario is not None or scale is not None:
            if out is None:
                given = "--scenario" if scenario is not None else "--scale"
                raise UserError(f"{given} needs --out DIR for the run folder")
            study = _study_config(
                ctx, scale, scenario, publish_hz, controller, controller_state, feedback,
                min_move_interval_s,
            )  # fmt: skip
            from neuromanip.studies.tele.study import run

            results = run(study, out, resume=resume, force=force, progress=progress_printer(quiet))
            for name in study.sessions:
                typer.echo(_session_line(name, results))
            typer.echo(f"results: {out / 'results.json'}")
            return
        if out is not None:
            raise UserError("--out is only used with --scenario or --scale")
        _check_viewer_host(viewer_host, viewer_public)
        from neuromanip.tele.server import ServerThread
        from neuromanip.tele.viewer.scene import HandViewer
        from neuromanip.tele.viewer.session import ViewerSession

        slave_config = SlaveConfig(
            camera_hz=camera_hz,
            controller=controller,
            controller_state=_state_path(controller_state),
            feedback=feedback,
            adapter=PWMAdapterConfig(min_interval_s=min_move_interval_s),
        )
        server = ServerThread(
            ServerConfig(port=0, publish_hz=publish_hz), slave_config=slave_config
        ).start()
        viewer = HandViewer(
            host=viewer_host, port=viewer_port, show_arm=show_arm, show_grasp=show_grasp,
            plain_lighting=plain_lighting,
        )  # fmt: skip
        session = ViewerSession(viewer, *server.address).start()
        typer.echo(f"viewer: http://{viewer_host}:{viewer.port} (Ctrl-C to stop)")
        try:
            _wait(duration_s)
        finally:
            session.stop()
            viewer.close()
            server.stop()


def tele_serve(
    host: Annotated[str, typer.Option(help=doc_of(ServerConfig, "host"))] = "127.0.0.1",
    port: Annotated[int, typer.Option(help=doc_of(ServerConfig, "port"))] = ServerConfig.port,
    token: Annotated[
        str | None,
        typer.Option(help=f"{doc_of(ServerConfig, 'token')}; or ${TOKEN_ENV}", envvar=TOKEN_ENV),
    ] = None,
    publish_hz: Annotated[
        float, typer.Option(help=doc_of(ServerConfig, "publish_hz"))
    ] = ServerConfig.publish_hz,
    camera_hz: Annotated[float, typer.Option(help=doc_of(SlaveConfig, "camera_hz"))] = 2.0,
    ambient_c: Annotated[
        float, typer.Option(help=doc_of(SlaveConfig, "ambient_c"))
    ] = SlaveConfig.ambient_c,
    max_clients: Annotated[
        int, typer.Option(help=doc_of(ServerConfig, "max_clients"))
    ] = ServerConfig.max_clients,
    max_message_bytes: Annotated[
        int, typer.Option(help=doc_of(ServerConfig, "max_message_bytes"))
    ] = ServerConfig.max_message_bytes,
    duration_s: Annotated[float, typer.Option(help="stop after this long (0: at Ctrl-C)")] = 0.0,
    controller: ControllerOption = SlaveConfig.controller,
    controller_state: ControllerStateOption = None,
    feedback: FeedbackOption = SlaveConfig.feedback,
    min_move_interval_s: MoveIntervalOption = PWMAdapterConfig.min_interval_s,
    tls_cert: Annotated[Path | None, typer.Option(help=doc_of(ServerConfig, "tls_cert"))] = None,
    tls_key: Annotated[Path | None, typer.Option(help=doc_of(ServerConfig, "tls_key"))] = None,
) -> None:
    """Run the slave server: SMA hand simulation, controller and camera, over TCP (TLS with
    --tls-cert; required, with --token, off loopback)."""
    import asyncio

    from neuromanip.tele.server import TeleServer, certificate_sha256

    _one_torch_thread()
    with user_errors():
        config = ServerConfig(
            host=host, port=port, token=token, publish_hz=publish_hz, max_clients=max_clients,
            max_message_bytes=max_message_bytes,
            tls_cert=str(tls_cert) if tls_cert is not None else None,
            tls_key=str(tls_key) if tls_key is not None else None,
        )  # fmt: skip
        transport = "plain TCP"
        if config.tls_cert is not None:
            transport = f"TLS, certificate SHA-256 {certificate_sha256(config.tls_cert)}"
        slave = SlaveConfig(
            camera_hz=camera_hz,
            ambient_c=ambient_c,
            controller=controller,
            controller_state=_state_path(controller_state),
            feedback=feedback,
            adapter=PWMAdapterConfig(min_interval_s=min_move_interval_s),
        )

        async def main() -> None:
            server = TeleServer(config, slave_config=slave)
            stop = asyncio.Event()
            await server.start()
            typer.echo(
                f"tele server on {server.address[0]}:{server.address[1]} ({transport}; "
                f"{'token required' if token else 'no token'}; camera: {server.camera_status}; "
                f"controller: {server.slave.describe()['controller']}; "
                f"feedback: {server.slave.feedback.status})",
            )
            if duration_s > 0:
                asyncio.get_running_loop().call_later(duration_s, stop.set)
            try:
                await stop.wait()
            finally:
                await server.close()

        try:
            asyncio.run(main())
        except KeyboardInterrupt:
            pass
        except OSError as exc:
            raise UserError(
                f"--host/--port: cannot listen on {host}:{port}: {exc.strerror}"
            ) from None


def tele_view(
    connect: Annotated[str, typer.Option(help="slave server HOST:PORT")],
    token: Annotated[
        str | None, typer.Option(help=f"the server's token; or ${TOKEN_ENV}", envvar=TOKEN_ENV)
    ] = None,
    viewer_host: Annotated[str, typer.Option(help="address of the browser viewer")] = "127.0.0.1",
    viewer_port: Annotated[int, typer.Option(help="port of the browser viewer")] = 8080,
    viewer_public: Annotated[
        bool, typer.Option(help="allow a non-loopback --viewer-host (it has no login)")
    ] = False,
    glove: Annotated[
        str | None,
        typer.Option(help="glove input: a CSV recording (replayed in a loop) or tcp:HOST:PORT"),
    ] = None,
    show_arm: Annotated[bool, typer.Option(help="also show the planar reaching arm")] = False,
    show_grasp: Annotated[
        bool, typer.Option(help="also show the grasp hand of seed 000 (curl slider)")
    ] = False,
    duration_s: Annotated[float, typer.Option(help="stop after this long (0: at Ctrl-C)")] = 0.0,
    plain_lighting: Annotated[
        bool, typer.Option(help="no environment map: fast under software WebGL")
    ] = False,
    tls_ca: Annotated[
        Path | None, typer.Option(help="connect over TLS, checking the server against this CA file")
    ] = None,
    tls_pin: Annotated[
        str | None,
        typer.Option(help="connect over TLS, accepting exactly this certificate (SHA-256 hex)"),
    ] = None,
    tls_server_name: Annotated[
        str | None, typer.Option(help="the name the server's certificate must carry")
    ] = None,
) -> None:
    """Open the browser viewer of a running slave server (`tele serve`)."""
    from neuromanip.tele.client import parse_address
    from neuromanip.tele.viewer.scene import HandViewer
    from neuromanip.tele.viewer.session import ViewerSession

    with user_errors():
        host, port = parse_address(connect)
        _check_viewer_host(viewer_host, viewer_public)
        if glove is not None and not glove.startswith("tcp:"):
            from neuromanip.tele.glove import read_glove_csv

            read_glove_csv(glove)  # fail now, with the reason, rather than in the thread
        viewer = HandViewer(
            host=viewer_host, port=viewer_port, show_arm=show_arm, show_grasp=show_grasp,
            plain_lighting=plain_lighting,
        )  # fmt: skip
        tls = None
        if tls_ca is not None or tls_pin is not None:
            from neuromanip.tele.config import ClientTLSConfig

            tls = ClientTLSConfig(
                ca_file=None if tls_ca is None else str(tls_ca),
                pin_sha256=tls_pin,
                server_name=tls_server_name,
            )
        session = ViewerSession(viewer, host, port, token=token, glove=glove, tls=tls).start()
        typer.echo(f"viewer: http://{viewer_host}:{viewer.port} → {host}:{port} (Ctrl-C to stop)")
        try:
            _wait(duration_s)
        finally:
            session.stop()
            viewer.close()


def tele_demo_scenario(
    file: Annotated[Path, typer.Argument(help="CSV file to write")],
    duration_s: Annotated[float, typer.Option(help="length of the session (s)")] = 8.0,
    rate_hz: Annotated[float, typer.Option(help="glove samples per second")] = 50.0,
) -> None:
    """Write the scripted operator session (fingers closing and opening) as a glove CSV."""
    from neuromanip.tele.glove import demo_recording, write_glove_csv

    with user_errors():
        if not (0 < duration_s <= 3600 and 1 <= rate_hz <= 1000):
            raise UserError("--duration-s must be in (0, 3600] and --rate-hz in [1, 1000]")
        write_glove_csv(file, demo_recording(duration_s, rate_hz))
    typer.echo(f"wrote {file}")


app = command_app(
    help="Telemanipulation of the SMA hand (seed 002): slave server, browser viewer, "
    "scripted sessions.",
    invoke_without_command=True,
)
app.callback(invoke_without_command=True)(tele_main)
app.command("serve")(tele_serve)
app.command("view")(tele_view)
app.command("demo-scenario")(tele_demo_scenario)
