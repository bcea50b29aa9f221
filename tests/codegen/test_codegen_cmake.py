"""The generated directory builds with CMake: alone, through add_subdirectory, and for a Cortex-M4F (issue 14)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest
from repo_paths import REPO

from fjr_symbolic.codegen import CodegenOptions, generate, write_files
from fjr_symbolic.codegen.templates import toolchain_file

pytestmark = [pytest.mark.needs_cmake, pytest.mark.needs_cc]



def _cmake(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(["cmake", *args], cwd=cwd, capture_output=True, text=True, check=False)


@pytest.fixture(scope="module")
def fresh_dir(tmp_path_factory, robot2, gains2):
    d = tmp_path_factory.mktemp("cmake") / "fjr_gen"
    write_files(generate(robot2, gains2, CodegenOptions(precision="single")), d)
    return d


def test_cmake_builds_the_library_and_the_example_with_warnings_as_errors(fresh_dir, tmp_path):
    build = tmp_path / "build"
    conf = _cmake("-S", str(fresh_dir), "-B", str(build), "-DCMAKE_EXPORT_COMPILE_COMMANDS=ON")
    assert conf.returncode == 0, conf.stderr
    made = _cmake("--build", str(build))
    assert made.returncode == 0, made.stdout + made.stderr
    assert (build / "libfjr_controller.a").exists()
    commands = json.loads((build / "compile_commands.json").read_text())
    lib_cmd = next(c["command"] for c in commands if c["file"].endswith("fjr_controller.c"))
    for flag in ("-Wall", "-Wextra", "-Werror", "-pedantic", "-std=c99"):
        assert flag in lib_cmd
    run = subprocess.run([str(build / "fjr_example")], capture_output=True, text=True, check=False)
    assert run.returncode == 0 and "0 ticks with a non-zero code" in run.stdout


def test_a_warning_in_the_controller_fails_the_cmake_build(fresh_dir, tmp_path):
    """Negative: the strict set really is an error set (an unused variable breaks the build)."""
    broken = tmp_path / "broken"
    shutil.copytree(fresh_dir, broken)
    src = broken / "fjr_controller.c"
    src.write_text(src.read_text().replace("void fjr_default_params(fjr_params *p)\n{",
                                           "void fjr_default_params(fjr_params *p)\n{\n    int unused_here;", 1))
    assert _cmake("-S", str(broken), "-B", str(tmp_path / "b")).returncode == 0
    made = _cmake("--build", str(tmp_path / "b"))
    assert made.returncode != 0 and "unused" in made.stdout + made.stderr


def test_add_subdirectory_from_a_firmware_project(fresh_dir, tmp_path):
    app = tmp_path / "app"
    app.mkdir()
    (app / "main.c").write_text('#include "fjr_controller.h"\nint main(void)\n{\n    fjr_params p;\n'
                                '    fjr_default_params(&p);\n    return p.newton_max_iter > 0 ? 0 : 1;\n}\n')
    (app / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.13)\nproject(app C)\n"
        f"add_subdirectory({fresh_dir.as_posix()} fjr_controller)\n"
        "add_executable(app main.c)\ntarget_link_libraries(app PRIVATE fjr_controller)\n")
    assert _cmake("-S", str(app), "-B", str(tmp_path / "b")).returncode == 0
    made = _cmake("--build", str(tmp_path / "b"))
    assert made.returncode == 0, made.stdout + made.stderr
    assert not (tmp_path / "b" / "fjr_controller" / "fjr_example").exists()  # the example only when top level
    assert subprocess.run([str(tmp_path / "b" / "app")], check=False).returncode == 0


@pytest.mark.needs_arm
@pytest.mark.needs_arm
def test_the_toolchain_file_builds_the_cortex_m4f_library(fresh_dir, tmp_path):
    tc = tmp_path / "arm-none-eabi-gcc.cmake"
    tc.write_text(toolchain_file())
    build = tmp_path / "m4"
    conf = _cmake("-S", str(fresh_dir), "-B", str(build), f"-DCMAKE_TOOLCHAIN_FILE={tc}")
    assert conf.returncode == 0, conf.stderr
    made = _cmake("--build", str(build))
    assert made.returncode == 0, made.stdout + made.stderr
    attrs = subprocess.run(["arm-none-eabi-readelf", "-A", str(build / "libfjr_controller.a")],
                           capture_output=True, text=True, check=True).stdout
    assert "Tag_CPU_name: \"7E-M\"" in attrs and "Tag_ABI_HardFP_use: SP only" in attrs


def test_the_committed_toolchain_file_is_the_template():
    assert (REPO / "codegen" / "cmake" / "arm-none-eabi-gcc.cmake").read_text() == toolchain_file()
