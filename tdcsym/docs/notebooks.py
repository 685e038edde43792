"""The notebooks as pages: each executed in a fresh kernel, then written as Markdown with its figures as files.

A notebook that raises fails the build, naming the notebook and the cell. The committed notebooks stay without
outputs (``tests/test_notebooks.py``); their outputs exist only in the built site. Progress bars (``tqdm``'s
carriage returns and ANSI colours) are reduced to the text a reader would last have seen.
"""

from __future__ import annotations

import re
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

__all__ = ["NotebookError", "execute_notebooks"]

_ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")


class NotebookError(RuntimeError):
    """A notebook raised while it was executed for the site (the message names the notebook and its cell)."""


def _last_frame(text: str) -> str:
    """What a terminal shows of ``text``: ANSI codes removed, each line after its last carriage return."""
    lines = _ANSI.sub("", text).split("\n")
    return "\n".join(line.rsplit("\r", 1)[-1] for line in lines)


def _execute(source: Path, workdir: Path, timeout: int):
    import nbformat
    from jupyter_client.manager import KernelManager
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    nb = nbformat.read(source, as_version=4)
    # Unix sockets in the scratch folder, not TCP ports on the machine (nor ipykernel's warning about them)
    km = KernelManager(kernel_name="python3", transport="ipc", ip=str(workdir / f".kernel-{source.stem}"))
    client = NotebookClient(nb, km=km, timeout=timeout, resources={"metadata": {"path": str(workdir)}})
    try:
        client.execute()
    except CellExecutionError as err:
        lines = _ANSI.sub("", str(err)).strip().splitlines()
        raise NotebookError(f"{source.name}: a cell raised: {lines[-1] if lines else err}") from None
    finally:  # a kernel manager given to the client is not shut down by it
        if km.has_kernel:
            km.shutdown_kernel(now=True)
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            if out.get("output_type") == "stream":
                out["text"] = _last_frame(out["text"])
    return nb


def _to_markdown(nb, stem: str, out_dir: Path, seconds: float) -> Path:
    """``nb`` as ``out_dir/stem.md``, its images in ``out_dir/stem_files/``, with a line saying when it ran."""
    from nbconvert import MarkdownExporter

    body, resources = MarkdownExporter().from_notebook_node(nb, resources={"output_files_dir": f"{stem}_files"})
    for name, data in resources.get("outputs", {}).items():
        path = out_dir / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    page = out_dir / f"{stem}.md"
    title, _, rest = body.lstrip().partition("\n")  # the notebook's first heading stays the page's title
    ran = (f"!!! note \"Executed when this site was built\"\n    Every output below was computed by the build "
           f"(`{stem}.ipynb`, {len(nb.cells)} cells, {seconds:.0f} s).")
    page.write_text(f"{title}\n\n{ran}\n{rest}" if title.startswith("# ") else f"{ran}\n\n{body}", encoding="utf-8")
    return page


def execute_notebooks(sources: list[Path], out_dir: Path, jobs: int = 2, timeout: int = 600,
                      progress: bool = True) -> list[Path]:
    """Execute ``sources`` (``jobs`` kernels at a time) and write each as a Markdown page into ``out_dir``.

    Args:
        sources: the ``.ipynb`` files, executed in a scratch folder (``out_dir``), never where they are stored.
        out_dir: the folder of the pages (``NAME.md``) and their figures (``NAME_files/``).
        jobs: kernels running at once.
        timeout: seconds a cell may run.
        progress: one line on stderr per finished notebook, with its time.

    Returns:
        The pages, in the order of ``sources``.

    Raises:
        NotebookError: a notebook raised (the first one to fail).
    """
    out_dir.mkdir(parents=True, exist_ok=True)

    def one(source: Path) -> Path:
        t0 = time.perf_counter()
        nb = _execute(source, out_dir, timeout)
        seconds = time.perf_counter() - t0
        page = _to_markdown(nb, source.stem, out_dir, seconds)
        if progress:
            print(f"  executed {source.name} ({seconds:.0f} s)", file=sys.stderr, flush=True)
        return page

    pool = ThreadPoolExecutor(max_workers=max(1, jobs))
    try:
        return list(pool.map(one, sources))
    finally:  # on a failure the notebooks not yet started are not started
        pool.shutdown(wait=True, cancel_futures=True)
