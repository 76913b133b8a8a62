# indi_hexapod: the INDI telescope driver for the hexapod mount on libindi (Debian libindi-dev),
# talking to the ACU over the TCS interface (docs/icd.md). Packages: mk/indi.deps.
# It runs on the observatory's PC, next to indiserver, not on the ACU: no part of a cross build.
# Its own link line: none of the project's libraries (it needs only ERFA), so the `main` of
# libindidriver (the driver's event loop) is the only one the linker sees.
ifndef CROSS
indi_hexapod_OBJ := $(patsubst %.cpp,$(BUILD)/obj/%.o,$(wildcard host-sim/indi_hexapod/*.cpp))
$(BUILD)/indi_hexapod: $(indi_hexapod_OBJ)
	$(CXX) $(CXXFLAGS) -o $@ $(indi_hexapod_OBJ) -lindidriver -lnova -lz -lerfa -lpthread
all: $(BUILD)/indi_hexapod
endif
$(BUILD)/obj/host-sim/indi_hexapod/%.o: CPPFLAGS += -isystem /usr/include/libindi
