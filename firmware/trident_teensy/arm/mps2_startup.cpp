// Reset for QEMU's mps2-an386: vector table, FPU on, then newlib's crt0 (_start: .bss, stack,
// semihosting argv, static constructors, main, exit through semihosting).
#include <cstdint>

extern "C" void _start();
extern "C" char __stack[];

extern "C" [[noreturn]] void reset_handler() {
  // CPACR: full access to CP10/CP11 before any float instruction.
  *reinterpret_cast<volatile uint32_t *>(0xE000ED88) |= 0xFu << 20;
  asm volatile("dsb\n isb");
  _start();
  for (;;) {
  }
}

extern "C" void fault_handler() {
  for (;;) {
  }
}

__attribute__((section(".vectors"), used)) void (*const vectors[16])() = {
    reinterpret_cast<void (*)()>(__stack), reset_handler, fault_handler, fault_handler,
    fault_handler, fault_handler, fault_handler, nullptr, nullptr, nullptr, nullptr,
    fault_handler, fault_handler, nullptr, fault_handler, fault_handler};
