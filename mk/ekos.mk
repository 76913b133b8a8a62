# make test-ekos: KStars/Ekos as the INDI client of build/indi_hexapod against hexsim serve, headless,
# in a loopback-only network namespace (tests/cli/test_ekos.sh; make test runs it too, with every
# tests/cli/test_*.sh). Packages: mk/ekos.deps. Screenshots of the Ekos window: build/ekos/.
.PHONY: test-ekos
test-ekos: deps
	@$(MAKE) --no-print-directory $(BUILD)/hexsim $(BUILD)/indi_hexapod
	@bash tests/cli/test_ekos.sh $(BUILD)
