# Install and package (issue 17): `make install DESTDIR=... PREFIX=...`, `make package` (Debian packages
# for amd64 and arm64 under build/pkg/: hexacu and hexhpc, one package, two units). Files: packaging/, scripts/package.sh; docs/install.md.
.PHONY: install package package-native

PREFIX     ?= /usr/local
SYSCONFDIR ?= /etc
BINDIR     := $(PREFIX)/bin
# systemd reads units from /usr/lib/systemd/system and /usr/local/lib/systemd/system: another PREFIX
# needs UNITDIR=/etc/systemd/system.
UNITDIR    ?= $(PREFIX)/lib/systemd/system
DATADIR    := $(PREFIX)/share/hexacu
DOCDIR     := $(PREFIX)/share/doc/hexacu
# Every file of docs/examples/ (the mount configuration and the files it names beside it) goes to
# SYSCONFDIR/hexacu/, so a configuration's relative paths hold after the install too.
# The example configuration and the files it names (relative to its folder: sets/ stays sets/).
EXAMPLES_DIR ?= docs/examples
EXAMPLES   ?= $(shell find $(EXAMPLES_DIR) -type f 2>/dev/null | sort)
INSTALL_DOCS := docs/hexacu.md docs/hexhpc.md docs/install.md

# The default geometry as a file (the text `hextool geometry` writes, docs/geometry.md section 6):
# the starting point for the measured one. Text, the same for every architecture.
build/pkg/default.geometry: build/hextool
	@mkdir -p $(@D)
	build/hextool geometry > $@.tmp && mv $@.tmp $@

# INSTALL_HEXACU: the binary to install (the native build's by default; scripts/package.sh passes the cross one).
INSTALL_HEXACU ?= $(BUILD)/hexacu
# INSTALL_HEXHPC: the independent safety level (docs/hexhpc.md), its own unit, its own user.
INSTALL_HEXHPC ?= $(BUILD)/hexhpc
install: $(INSTALL_HEXACU) $(INSTALL_HEXHPC) build/pkg/default.geometry
	install -d $(DESTDIR)$(BINDIR) $(DESTDIR)$(UNITDIR) $(DESTDIR)$(DATADIR) $(DESTDIR)$(DOCDIR) \
	  $(DESTDIR)$(SYSCONFDIR)/hexacu $(DESTDIR)$(PREFIX)/lib/sysusers.d
	install -m 0755 $(INSTALL_HEXACU) $(DESTDIR)$(BINDIR)/hexacu
	sed -e 's|@BINDIR@|$(BINDIR)|g' -e 's|@SYSCONFDIR@|$(SYSCONFDIR)|g' -e 's|@DOCDIR@|$(DOCDIR)|g' \
	  packaging/hexacu.service.in > $(DESTDIR)$(UNITDIR)/hexacu.service
	chmod 0644 $(DESTDIR)$(UNITDIR)/hexacu.service
	install -m 0644 packaging/sysusers-hexacu.conf $(DESTDIR)$(PREFIX)/lib/sysusers.d/hexacu.conf
	install -m 0755 $(INSTALL_HEXHPC) $(DESTDIR)$(BINDIR)/hexhpc
	sed -e 's|@BINDIR@|$(BINDIR)|g' -e 's|@SYSCONFDIR@|$(SYSCONFDIR)|g' -e 's|@DOCDIR@|$(DOCDIR)|g' \
	  packaging/hexhpc.service.in > $(DESTDIR)$(UNITDIR)/hexhpc.service
	chmod 0644 $(DESTDIR)$(UNITDIR)/hexhpc.service
	install -m 0644 packaging/sysusers-hexhpc.conf $(DESTDIR)$(PREFIX)/lib/sysusers.d/hexhpc.conf
	install -m 0644 build/pkg/default.geometry $(DESTDIR)$(DATADIR)/default.geometry
	install -m 0644 $(INSTALL_DOCS) $(DESTDIR)$(DOCDIR)/
	$(foreach f,$(EXAMPLES),install -D -m 0644 $(f) $(DESTDIR)$(SYSCONFDIR)/hexacu/$(patsubst $(EXAMPLES_DIR)/%,%,$(f)) &&) true

# Both packages: the native build (amd64 on these machines), then the arm64 cross build (scripts/aarch64.sh
# deps installs its compiler and the arm64 libraries), then the package checks on both.
package: deps
	@ARCH=aarch64 bash scripts/aarch64.sh deps
	@$(MAKE) --no-print-directory package-native
	@$(MAKE) --no-print-directory ARCH=aarch64 build/aarch64/hexacu build/aarch64/hexhpc
	@bash scripts/package.sh arm64 build/aarch64/hexacu
	@bash tests/cli/test_package.sh --check build/pkg/hexacu_*_$$(dpkg --print-architecture).deb build/pkg/hexacu_*_arm64.deb

# The native package alone (make test's package group).
package-native:
	@$(MAKE) --no-print-directory build/hexacu build/hexhpc build/hextool
	@bash scripts/package.sh $$(dpkg --print-architecture) build/hexacu
