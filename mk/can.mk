# CAN part (issue 5): the target binary hexacu, the SocketCAN test under qemu.
PROGRAMS += hexacu
hexacu_SRC := firmware/main_hexacu.cpp
hexacu_LIBS = $(TARGET_LIBS)  # the loop libraries only: no simulation in the target
hexacu_LDLIBS := -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free
# The SocketCAN test links build/static/hexacu and build/static/hexsim from the same objects (Makefile).

.PHONY: test-socketcan
test-socketcan: deps
	@bash tests/socketcan/run.sh
