# The live engineering view (issue 22): host-sim/hexview/ (the gateway hexview.py and its page), its
# JavaScript libraries from npm (host-sim/hexview/package-lock.json, npm ci into build/npm/node_modules,
# outside the source tree), the test in headless chromium (make test-ui; part of make test as the
# group tests/cli/test_ui.sh). Docs: docs/liveview.md. Packages: mk/ui.deps.
.PHONY: ui-npm test-ui

UI_NPM := build/npm
UI_STAMP := $(UI_NPM)/node_modules/.package-lock.json
# `make deps` runs npm ci once the Debian packages are there, and again only when the lockfile changes.
deps: ui-npm
ui-npm: $(UI_STAMP)
$(UI_STAMP): host-sim/hexview/package.json host-sim/hexview/package-lock.json
	@ARCH=$(ARCH) bash scripts/deps.sh
	@mkdir -p $(UI_NPM)
	@cp host-sim/hexview/package.json host-sim/hexview/package-lock.json $(UI_NPM)/
	@echo "deps: npm ci in $(UI_NPM) (three, uplot, puppeteer-core)"
	@cd $(UI_NPM) && npm ci --no-audit --no-fund --loglevel=error >/dev/null
	@touch $@

test-ui: deps
	@$(MAKE) --no-print-directory $(BUILD)/hexsim $(BUILD)/hextool
	@bash tests/cli/test_ui.sh $(BUILD)

# The gateway's load on the ACU (docs/benchmarks.md): hexsim rt-check alone, with hexview, with
# hexview and five chromium pages; UI_LOAD_S seconds each (default 20).
UI_LOAD_S ?= 20
.PHONY: ui-load
ui-load: deps
	@$(MAKE) --no-print-directory $(BUILD)/hexsim $(BUILD)/hextool
	@node tests/ui/load_bench.mjs $(BUILD) $(UI_LOAD_S)
