# Thin wrapper over CMake + Ninja. `make build` builds into build/ (build/bin/ocelli).
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=

FUZZ_SECONDS ?= 60
SOAK_SECONDS ?= 600

.PHONY: deps configure build test demo bench clean format fuzz asan tsan soak

deps:
	bash scripts/install-deps

configure:
	@if [ ! -f $(BUILD_DIR)/build.ninja ]; then \
	  cmake -S . -B $(BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS); fi

build: deps configure
	cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS) --timeout 600

demo: build
	$(BUILD_DIR)/bin/ocelli demo

bench: build
	$(BUILD_DIR)/bin/ocelli bench all --json

# Robustness (docs/robustness.md): each libFuzzer target for FUZZ_SECONDS (build-asan,
# clang); the tests under ASan + UBSan (build-asan) and the threaded parts' tests under
# TSan (build-tsan); a main and 4 nodes at 120 frame sets/s for SOAK_SECONDS.
fuzz: deps
	FUZZ_SECONDS=$(FUZZ_SECONDS) JOBS=$(JOBS) bash scripts/fuzz

asan: deps
	JOBS=$(JOBS) bash scripts/sanitize address

tsan: deps
	JOBS=$(JOBS) bash scripts/sanitize thread

soak: build
	python3 scripts/soak --seconds $(SOAK_SECONDS) --exe $(BUILD_DIR)/bin/ocelli

format:
	git ls-files '*.h' '*.cc' | xargs clang-format -i

clean:
	rm -rf $(BUILD_DIR)
