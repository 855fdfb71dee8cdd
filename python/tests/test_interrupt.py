"""Ctrl-C (SIGINT) stops a long match cleanly with KeyboardInterrupt, at the next stage."""
import textwrap

from conftest import interrupt_child

CHILD = textwrap.dedent(
    """
    import signal, sys, time
    import spectral_corr
    # a child started from a background job inherits SIGINT ignored, and Python then installs no
    # KeyboardInterrupt handler: install the one an interactive user has
    signal.signal(signal.SIGINT, signal.default_int_handler)
    a = spectral_corr.read_mesh(sys.argv[1])
    b = spectral_corr.read_mesh(sys.argv[2])
    def progress(line):
        print("stage", line, flush=True)
    try:
        spectral_corr.match(a, b, refine=20, progress=progress)
        print("finished", flush=True)
    except KeyboardInterrupt:
        print("interrupted", flush=True)
    # the interpreter and the module are fine afterwards
    r = spectral_corr.match(a, b, samples=40, hypotheses=1, symmetry_maps=0, refine=0)
    print("next match", len(r.map), flush=True)
    """
)


def test_ctrl_c_interrupts_a_match():
    # the first stage of the pair's own work: the match is well under way
    returncode, lines, latency = interrupt_child(CHILD, ready=lambda line: "alignment" in line)
    assert returncode == 0, lines
    assert "interrupted" in lines and "finished" not in lines, lines
    assert "next match 2562" in lines, lines
    # stopped within a stage or two, long before the 20 refinement rounds
    assert not any("round 20/20" in s for s in lines), lines
    assert latency < 60, latency
