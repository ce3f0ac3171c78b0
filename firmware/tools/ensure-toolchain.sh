#!/bin/sh
# Installs what `make check` needs and this machine lacks: Debian's
# arm-none-eabi cross compiler and newlib, and clang with the libFuzzer and
# sanitizer runtimes. Idempotent and non-interactive; needs root (or sudo).
set -eu

have_fuzzer() {
    command -v clang >/dev/null 2>&1 || return 1
    tmp=$(mktemp -d)
    printf 'int LLVMFuzzerTestOneInput(const unsigned char *d, unsigned long n) { (void)d; (void)n; return 0; }\n' \
        > "$tmp/t.c"
    if clang -fsanitize=fuzzer,address,undefined "$tmp/t.c" -o "$tmp/t" >/dev/null 2>&1; then
        rm -rf "$tmp"
        return 0
    fi
    rm -rf "$tmp"
    return 1
}

have_arm() {
    command -v arm-none-eabi-gcc >/dev/null 2>&1 || return 1
    # newlib-nano must be there too (the link uses --specs=nano.specs).
    [ -n "$(arm-none-eabi-gcc -mcpu=cortex-m0plus -mthumb -print-file-name=libc_nano.a | grep /)" ] &&
        [ -f "$(arm-none-eabi-gcc -mcpu=cortex-m0plus -mthumb -print-file-name=libc_nano.a)" ]
}

pkgs=""
have_arm || pkgs="$pkgs gcc-arm-none-eabi libnewlib-arm-none-eabi"
have_fuzzer || pkgs="$pkgs clang"
if [ -z "$pkgs" ]; then
    echo "toolchain: arm-none-eabi-gcc $(arm-none-eabi-gcc -dumpversion), $(clang --version | head -1)"
    exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null 2>&1 || { echo "toolchain: need root to install:$pkgs" >&2; exit 1; }
    SUDO="sudo -n"
fi
echo "toolchain: installing$pkgs"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
# shellcheck disable=SC2086
$SUDO apt-get install -y -qq $pkgs >/dev/null
if ! have_fuzzer; then
    # Some releases ship the fuzzer/sanitizer runtimes separately.
    ver=$(clang --version | sed -n 's/.*clang version \([0-9]*\).*/\1/p' | head -1)
    $SUDO apt-get install -y -qq "libclang-rt-$ver-dev" >/dev/null || true
fi
have_arm || { echo "toolchain: arm-none-eabi-gcc still missing" >&2; exit 1; }
have_fuzzer || { echo "toolchain: clang cannot link -fsanitize=fuzzer" >&2; exit 1; }
echo "toolchain: arm-none-eabi-gcc $(arm-none-eabi-gcc -dumpversion), $(clang --version | head -1)"
