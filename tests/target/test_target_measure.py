"""Cost of the generated controller on the emulated boards: instructions, stack, sizes (issue 14, item 2)."""

from __future__ import annotations

import subprocess

import pytest

from fjr_symbolic.codegen import CodegenOptions, generate, write_files
from fjr_symbolic.target.firmware import Board, build_firmware
from fjr_symbolic.target.measure import call_graph, count_instructions, link_sizes, measure_cost, su_frames

pytestmark = pytest.mark.needs_qemu


def _firmware(tmp_path, robot, gains, board=Board.CORTEX_M4, precision="single", patch=None):
    ctl = tmp_path / "ctl"
    write_files(generate(robot, gains, CodegenOptions(precision=precision)), ctl)
    if patch is not None:
        src = (ctl / "fjr_controller.c").read_text()
        assert patch[0] in src
        (ctl / "fjr_controller.c").write_text(src.replace(patch[0], patch[1], 1))
    return build_firmware(ctl, tmp_path / "fw", board)


@pytest.fixture(scope="module")
def m4_cost(tmp_path_factory, robot2, gains2):
    fw = _firmware(tmp_path_factory.mktemp("m4"), robot2, gains2)
    return fw, measure_cost(fw, campaign_calls=3000)


def test_instruction_counts_at_rest_and_at_the_cap(m4_cost):
    _, cost = m4_cost
    assert cost.newton_rest == 1 and cost.newton_worst == 8  # FJR_NEWTON_CAP of the default build
    assert 200 < cost.instructions_rest < cost.instructions_worst < 10_000
    lo, hi = cost.tick_share()
    assert 0 < lo < hi < 1


def test_static_stack_bounds_the_painted_one_and_matches_fstack_usage(m4_cost):
    fw, cost = m4_cost
    assert cost.stack_painted <= cost.stack_static <= cost.stack_painted + 64
    assert cost.stack_path[0] == "fjr_step"
    frames, _, _ = call_graph(fw)
    su = su_frames(fw)
    linked = {k: v for k, v in su.items() if k in frames}
    assert {"fjr_step", "fjr_law_core", "fjr_newton"} <= set(linked)
    assert all(frames[k] == v for k, v in linked.items()), (linked, {k: frames[k] for k in linked})


def test_link_map_sizes_add_up_to_the_elf(m4_cost):
    fw, cost = m4_cost
    text, data, _ = (int(x) for x in subprocess.run(["arm-none-eabi-size", str(fw.elf)], capture_output=True,
                                                     text=True, check=True).stdout.splitlines()[1].split()[:3])
    sizes = link_sizes(fw)
    flash = sum(v["flash"] for v in sizes.values())
    assert text + data - 64 <= flash <= text + data  # alignment padding is not attributed
    assert sizes["controller"]["ram"] == 0  # no static mutable data in the controller
    assert 0 < cost.controller_flash() < fw.spec.flash_kib * 1024


def test_a_bigger_frame_in_fjr_step_is_measured(tmp_path, robot2, gains2, m4_cost):
    """Negative: 512 more bytes of locals in fjr_step show in both the static and the painted depth."""
    _, base = m4_cost
    patch = ("    int i, iter = 0, cached, attempt, rc = fjr_check_params(p);\n",
             ("    int i, iter = 0, cached, attempt, rc = fjr_check_params(p);\n"
              "    volatile fjr_real pad[128];\n    pad[127] = 0; pad[0] = pad[127];\n"))
    cost = measure_cost(_firmware(tmp_path, robot2, gains2, patch=patch), campaign_calls=500)
    assert cost.stack_static >= base.stack_static + 512
    assert cost.stack_painted >= base.stack_painted + 512


def test_soft_float_costs_more_on_the_cortex_m3(tmp_path, robot2, gains2, m4_cost):
    _, m4 = m4_cost
    m3 = measure_cost(_firmware(tmp_path, robot2, gains2, Board.CORTEX_M3), campaign_calls=500)
    assert m3.newton_worst == m4.newton_worst
    assert m3.instructions_worst > 5 * m4.instructions_worst


def test_the_trace_counts_each_executed_instruction_once(tmp_path, robot2, gains2):
    """The counting method against the disassembly: fjr_default_params has no branch but its
    return, so each of its instructions runs exactly once per call."""
    fw = _firmware(tmp_path, robot2, gains2)
    counts = count_instructions(fw, tmp_path / "trace.log")
    text = subprocess.run(["arm-none-eabi-objdump", "-d", "--no-show-raw-insn", str(fw.elf)], capture_output=True,
                          text=True, check=True).stdout
    body = text.split("<fjr_default_params>:\n", 1)[1].split("\n\n", 1)[0].splitlines()
    insns = [line.split("\t")[1].split()[0] for line in body if "\t" in line]
    branches = [op for op in insns if op.startswith("b") and op not in ("bic", "bics")]
    assert branches in (["bx"], []), branches
    assert counts["instructions_default_params"] == len([op for op in insns if not op.startswith(".")])
