"""The targets a package can be exported for: the host, and Cortex-M boards with a
single-precision FPU, each with its compiler, flags, memory map and the QEMU board that
emulates it (``ribbonopt export --target``; docs/codegen.md, "Embedded targets")."""

from __future__ import annotations

from dataclasses import dataclass

from ribbonopt.registry import KindRecipe, recipe

__all__ = ["Target", "TARGETS", "target_named", "WARNING_FLAGS"]

#: Every build of the controller: no silent double arithmetic on a single-precision FPU
#: (-Wdouble-promotion), no silent narrowing (-Wconversion), warnings are errors.
WARNING_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wconversion", "-Wdouble-promotion",
                 "-ffp-contract=off")


@dataclass(frozen=True)
class Target:
    name: str
    description: str
    compiler: str  # the executable's name
    arch_flags: tuple[str, ...]
    opt: str
    real: str  # "double" or "float": the controller's ro_real on this target
    ring_format: str  # the delay line's default storage on this target
    #: (origin, length) of code and of RAM in the linker script; None for the host
    flash: tuple[int, int] | None = None
    ram: tuple[int, int] | None = None
    #: the QEMU machine and CPU that emulate the board (qemu-system-arm)
    qemu_machine: str | None = None
    qemu_cpu: str | None = None
    #: budgets the export reports against (bytes): state, ro_step's stack, code of the controller
    state_budget: int = 4096
    stack_budget: int = 1024
    text_budget: int = 16384

    @property
    def embedded(self) -> bool:
        return self.flash is not None

    @property
    def cflags(self) -> tuple[str, ...]:
        flo = ("-DRIBBONOPT_USE_FLOAT",) if self.real == "float" else ()
        emb = ("-ffunction-sections", "-fdata-sections", "-fstack-usage", "-fno-math-errno") if self.embedded else ()
        return (*WARNING_FLAGS, self.opt, *self.arch_flags, *emb, *flo)


TARGETS = {
    "host": Target("host", "this machine's C compiler (gcc, clang); double precision, the twin's twin",
                   "cc", (), "-O2", "double", "real"),
    # MPS2 boards in QEMU: 4 MiB of SSRAM for code at 0, 4 MiB at 0x20000000 for data
    "cortex-m4f": Target("cortex-m4f", "Arm Cortex-M4 with FPv4-SP (single-precision FPU), e.g. STM32F4; "
                         "emulated by QEMU's mps2-an386", "arm-none-eabi-gcc",
                         ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"), "-Os", "float", "q15",
                         (0x00000000, 0x400000), (0x20000000, 0x400000), "mps2-an386", "cortex-m4"),
    "cortex-m7": Target("cortex-m7", "Arm Cortex-M7 using its single-precision FPU (FPv5-SP), e.g. STM32F7/H7; "
                        "emulated by QEMU's mps2-an500", "arm-none-eabi-gcc",
                        ("-mcpu=cortex-m7", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv5-sp-d16"), "-O2", "float", "q15",
                        (0x00000000, 0x400000), (0x20000000, 0x400000), "mps2-an500", "cortex-m7"),
}


def target_named(name: str) -> Target:
    from ribbonopt.errors import ProblemError

    try:
        return TARGETS[name]
    except KeyError:
        raise ProblemError(f"target {name!r} is not one of {', '.join(TARGETS)}", key="--target") from None


recipe(KindRecipe(
    "export target", "codegen/targets.py: TARGETS",
    "Target: compiler, flags, precision, delay-line storage, memory map, QEMU board, budgets",
    ("codegen/targets.py",), ("docs/codegen.md",),
    "its Target entry",
    "export --target's choices, the cross build, the QEMU replay and the budget report"))
