# indi_hexapod: the INDI telescope driver for the hexapod mount on libindi (Debian libindi-dev),
# talking to the ACU over the TCS interface (docs/icd.md). Packages: mk/indi.deps.
PROGRAMS += indi_hexapod
indi_hexapod_LDLIBS := -lindidriver -lnova -lz
$(BUILD)/obj/host-sim/indi_hexapod/%.o: CPPFLAGS += -isystem /usr/include/libindi
