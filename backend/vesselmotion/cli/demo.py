"""``vesselmotion demo install|remove``: the first-run demo berth (see ``vesselmotion.demo``)."""

from __future__ import annotations

import click

from . import main

__all__ = ["demo"]


@main.group()
def demo() -> None:
    """A demo berth: a synthetic recording measured by the worker and a live demo camera."""


def _progress(done: int, total: int) -> None:
    if done == total or done % max(1, total // 10) == 0:
        click.echo(f"\rrendering the demo clip {done}/{total}", nl=done == total, err=True)


@demo.command("install")
@click.option("--base-url", default="http://127.0.0.1:8000", show_default=True,
              help="Where the API will listen: the demo live source reads its demo camera there.")
def install(base_url: str) -> None:
    """Install the demo (idempotent: a second run keeps what is there)."""
    from ..demo.install import install_demo
    from ..settings import load_settings

    report = install_demo(load_settings(), base_url, _progress)
    for line in report.lines:
        click.echo(line)
    click.echo("demo installed; remove it with: vesselmotion demo remove")


@demo.command("remove")
def remove() -> None:
    """Remove the demo berth, its sources and samples, and the cached clip."""
    from ..demo.install import remove_demo
    from ..settings import load_settings

    for line in remove_demo(load_settings()).lines:
        click.echo(line)
