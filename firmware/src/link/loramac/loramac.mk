# Included by firmware/Makefile when LORAMAC_NODE_DIR points at a
# LoRaMac-node checkout (tested layout: tag v4.7.0). Builds the stack's
# B-L072Z-LRWAN1 board, SX1276 radio, MAC (EU868), soft secure element and
# LmHandler with its packages, plus this firmware's app, light driver, ADC
# and link. Nothing of LoRaMac-node is copied into this repository.
#
#   make -C firmware target LORAMAC_NODE_DIR=/path/to/LoRaMac-node
#
# The stack and our code each have a "board.h": they are compiled as two
# groups with different include paths and meet only in lmn_shim.h.

LMN := $(LORAMAC_NODE_DIR)/src
LMN_BOARD := $(LMN)/boards/B-L072Z-LRWAN1
LMN_HAL := $(LMN)/boards/mcu/stm32/STM32L0xx_HAL_Driver
TARGET_NAME := vlp-node-loramac

LMN_DEFS := -DSTM32L072xx -DUSE_HAL_DRIVER -DSOFT_SE -DSECURE_ELEMENT_PRE_PROVISIONED \
            -DREGION_EU868 -DACTIVE_REGION=LORAMAC_REGION_EU868 -DLORAMAC_CLASSB_ENABLED=0
LMN_INC := -I$(LMN_BOARD) -I$(LMN_BOARD)/cmsis -I$(LMN)/boards/mcu/stm32 -I$(LMN)/boards/mcu/stm32/cmsis \
           -I$(LMN_HAL)/Inc -I$(LMN)/boards -I$(LMN)/system -I$(LMN)/radio -I$(LMN)/radio/sx1276 \
           -I$(LMN)/mac -I$(LMN)/mac/region -I$(LMN)/peripherals -I$(LMN)/peripherals/soft-se \
           -I$(LMN)/apps/LoRaMac/common -I$(LMN)/apps/LoRaMac/common/LmHandler \
           -I$(LMN)/apps/LoRaMac/common/LmHandler/packages -Isrc/link

LMN_SRC := $(filter-out %/i2c-board.c %/iwdg.c %/radio_board.c %/ral_sx127x_bsp.c %/sx127x_hal.c, \
             $(wildcard $(LMN_BOARD)/*.c)) \
           $(LMN)/boards/mcu/utilities.c $(LMN_BOARD)/cmsis/system_stm32l0xx.c \
           $(addprefix $(LMN_HAL)/Src/stm32l0xx_hal, .c _adc.c _adc_ex.c _cortex.c _dma.c _flash.c _flash_ex.c \
             _gpio.c _i2c.c _i2c_ex.c _pwr.c _pwr_ex.c _rcc.c _rcc_ex.c _rtc.c _rtc_ex.c _spi.c _uart.c _uart_ex.c) \
           $(wildcard $(LMN)/system/*.c) $(LMN)/radio/sx1276/sx1276.c \
           $(wildcard $(LMN)/mac/*.c) $(LMN)/mac/region/Region.c $(LMN)/mac/region/RegionCommon.c \
           $(LMN)/mac/region/RegionEU868.c $(wildcard $(LMN)/peripherals/soft-se/*.c) \
           $(wildcard $(LMN)/apps/LoRaMac/common/LmHandler/*.c) \
           $(wildcard $(LMN)/apps/LoRaMac/common/LmHandler/packages/*.c) \
           $(LMN)/apps/LoRaMac/common/NvmDataMgmt.c \
           src/link/loramac/lmn_shim.c src/link/loramac/link_loramac.c
LMN_ASM := $(LMN_BOARD)/cmsis/arm-gcc/startup_stm32l072xx.s
LMN_OBJ := $(patsubst %,$(B)/lmn/%.o,$(notdir $(LMN_SRC) $(LMN_ASM)))

# Our side: app, light driver, ADC and the board.h-on-shim glue.
TARGET_SRC := $(APP_SRC) src/main.c src/link/link.c $(PORT_LIGHT_SRC) src/link/loramac/board_lmn.c
TARGET_INC += -Isrc/link/loramac
TARGET_EXTRA_OBJ := $(LMN_OBJ)
LDSCRIPT := $(LMN_BOARD)/cmsis/arm-gcc/stm32l072xx_flash.ld
TARGET_LINK := -T $(LDSCRIPT) --specs=nano.specs --specs=nosys.specs -Wl,--gc-sections

# Third-party code is built with its own expectations, not our -Werror set.
LMN_CFLAGS := -std=gnu11 -Os -g $(TARGET_CPU) -ffunction-sections -fdata-sections $(LMN_DEFS) $(LMN_INC)

vpath %.c $(sort $(dir $(LMN_SRC)))
vpath %.s $(dir $(LMN_ASM))

$(B)/lmn/%.c.o: %.c | $(B)/lmn/.d
	$(ARM)gcc $(LMN_CFLAGS) -c $< -o $@

$(B)/lmn/%.s.o: %.s | $(B)/lmn/.d
	$(ARM)gcc $(TARGET_CPU) -c $< -o $@

ifeq ($(wildcard $(LMN)/mac/LoRaMac.c),)
$(error LORAMAC_NODE_DIR=$(LORAMAC_NODE_DIR) is not a LoRaMac-node checkout (no src/mac/LoRaMac.c))
endif
