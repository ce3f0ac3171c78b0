#!/bin/sh
# Prints flash and RAM use of an ELF and fails if they exceed the part.
# usage: mem_report.sh <size tool> <elf> <flash bytes> <ram bytes>
set -eu
SIZE=$1 ELF=$2 FLASH_MAX=$3 RAM_MAX=$4
# Berkeley format: text data bss dec hex filename. Flash holds text + the
# .data initialisers; RAM holds data + bss (which includes the stack section).
set -- $("$SIZE" -B "$ELF" | awk 'NR == 2 {print $1, $2, $3}')
TEXT=$1 DATA=$2 BSS=$3
STACK=$("$SIZE" -A "$ELF" | awk '$1 == ".stack" {print $2}')
FLASH=$((TEXT + DATA))
RAM=$((DATA + BSS))
printf 'flash: %d / %d bytes (%d.%d %%)\n' "$FLASH" "$FLASH_MAX" $(((FLASH * 1000 + FLASH_MAX / 2) / FLASH_MAX / 10)) $(((FLASH * 1000 + FLASH_MAX / 2) / FLASH_MAX % 10))
printf 'ram:   %d / %d bytes (%d.%d %%), of which stack %d\n' "$RAM" "$RAM_MAX" $(((RAM * 1000 + RAM_MAX / 2) / RAM_MAX / 10)) $(((RAM * 1000 + RAM_MAX / 2) / RAM_MAX % 10)) "${STACK:-0}"
printf '{"flash_bytes": %d, "flash_max": %d, "ram_bytes": %d, "ram_max": %d, "stack_bytes": %d}\n' "$FLASH" "$FLASH_MAX" "$RAM" "$RAM_MAX" "${STACK:-0}"
if [ "$FLASH" -gt "$FLASH_MAX" ] || [ "$RAM" -gt "$RAM_MAX" ]; then
    echo "image does not fit the STM32L072CZ" >&2
    exit 1
fi
