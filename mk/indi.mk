# indi_hexapod: the INDI telescope driver for the hexapod mount on libindi (Debian libindi-dev),
# talking to the ACU over the TCS interface (docs/icd.md). Packages: mk/indi.deps.
# It runs on the observatory's PC, next to indiserver, not on the ACU: no part of a cross build.
ifndef CROSS
PROGRAMS += indi_hexapod
endif
indi_hexapod_LDLIBS := -lindidriver -lnova -lz
$(BUILD)/obj/host-sim/indi_hexapod/%.o: CPPFLAGS += -isystem /usr/include/libindi
