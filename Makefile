# The two commands: `make demo` and `make test`. Each builds .venv by itself on first use.
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench firmware clean

$(STAMP): pyproject.toml scripts/find_python.sh
	@py=$$(sh scripts/find_python.sh) || exit 1; \
	echo "using $$py"; \
	[ -x $(BIN)/python ] || "$$py" -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test,notebooks,ray]'
	@touch $(STAMP)

demo: $(STAMP)
	$(BIN)/ckm demo --out out

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

bench: $(STAMP)
	for f in bench/[!_]*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

# The firmware's core tests, its PC device, the Teensy layer's compile check and, where Debian's
# arm-none-eabi toolchain is installed, the Cortex-M7 build and its size; installs nothing, says what is missing.
firmware:
	$(MAKE) -s -C firmware test host teensy-check
	$(MAKE) -s -C firmware size

clean:
	rm -rf $(VENV) out .pytest_cache firmware/build
