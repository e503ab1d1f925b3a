# The two commands of the README, and their parts.
#   make demo   install what is missing, build (Release), then `caustic run` the sample image at the paper's
#               setup into out/camera-run (open out/camera-run/index.html); `make demo-run` is the run alone (no build),
#               with DEMO_IMAGE, DEMO_JOB, DEMO_OUT and CAUSTIC to point it elsewhere
#   make test   install what is missing, build (Release), run every test
# Both need root for apt on a fresh Debian 12 machine; nothing else is downloaded.

# Build and test dependencies, all from Debian 12's archive. linuxcnc-uspace brings
# rs274, LinuxCNC's standalone G-code interpreter: a test reads our G-code with it.
# chromium: a test renders `caustic run`'s report headless (every picture loads, no console errors).
PACKAGES := cmake make g++ pkg-config \
	libeigen3-dev libspdlog-dev libfmt-dev nlohmann-json3-dev libcli11-dev libtomlplusplus-dev \
	libstb-dev libpng-dev zlib1g-dev libfftw3-dev libgtest-dev libgmock-dev \
	libopenmesh-dev libserialport-dev \
	linuxcnc-uspace chromium
# Only for `make bench`'s index comparison (bench/bench_em_index.cpp).
BENCH_PACKAGES := libcgal-dev
# Only for `make fuzz` (libFuzzer needs clang and its runtime, libclang_rt.fuzzer, from libclang-rt-14-dev).
FUZZ_PACKAGES := clang libclang-rt-14-dev
# Only for `make format` and `make format-check` (.clang-format).
FORMAT_PACKAGES := clang-format
# Only to regenerate test fixtures (tests/fixtures/make_*.py), not to run the tests.
FIXTURE_PACKAGES := python3-skimage python3-numpy python3-scipy

JOBS ?= 2
# Warnings are errors in the Release build (CI's too); WERROR=OFF to build past one while working.
# GCC 12 reports "x" + std::string as an overlapping memcpy at -O3 (a false -Wrestrict, GCC PR 105651):
# build such strings by appending (test::quoted, postproc/dialect.cpp) rather than silencing the warning.
WERROR ?= ON
BUILD := build/release
ASAN_BUILD := build/asan
CAUSTIC := $(BUILD)/apps/caustic
DEMO_IMAGE := examples/camera.png
DEMO_JOB := configs/jobs/paper.toml
DEMO_OUT := out/camera-run

.PHONY: demo demo-run test test-sanitize deps fixture-deps bench-deps fuzz-deps format-deps build bench fuzz format format-check fixtures clean

define install_missing
	@missing=""; for p in $(1); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q 'install ok installed' || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "installing:$$missing"; \
	  export DEBIAN_FRONTEND=noninteractive; \
	  apt-get install -y --no-install-recommends $$missing || \
	    { apt-get update && apt-get install -y --no-install-recommends $$missing; }; \
	fi
endef

deps:
	$(call install_missing,$(PACKAGES))

fixture-deps:
	$(call install_missing,$(FIXTURE_PACKAGES))

bench-deps:
	$(call install_missing,$(BENCH_PACKAGES))

fuzz-deps:
	$(call install_missing,$(FUZZ_PACKAGES))

format-deps:
	$(call install_missing,$(FORMAT_PACKAGES))

# The benchmarks are built only by `make bench` (CI time: see .ci/run).
build: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DCAUSTIC_BUILD_BENCH=OFF -DCAUSTIC_WERROR=$(WERROR)
	cmake --build $(BUILD) -j$(JOBS)

demo: build
	$(MAKE) --no-print-directory demo-run

# The demo's run alone: no build (a test runs it on the small job with its own binary).
demo-run:
	$(CAUSTIC) run $(DEMO_IMAGE) -o $(DEMO_OUT) --job $(DEMO_JOB)

test: build
	ctest --test-dir $(BUILD) --output-on-failure -j$(JOBS)

# One configuration with AddressSanitizer and UndefinedBehaviorSanitizer (CI).
test-sanitize: deps
	cmake -S . -B $(ASAN_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCAUSTIC_SANITIZE=ON -DCAUSTIC_BUILD_BENCH=OFF \
	  '-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG'
	cmake --build $(ASAN_BUILD) -j$(JOBS)
	ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  ctest --test-dir $(ASAN_BUILD) --output-on-failure -j$(JOBS)

bench: bench-deps build
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DCAUSTIC_BUILD_BENCH=ON
	cmake --build $(BUILD) -j$(JOBS)
	$(BUILD)/bench/bench_decompose examples/camera.png
	$(BUILD)/bench/bench_em_index examples/camera.png

# libFuzzer targets for the parsers (tests/fuzz/CMakeLists.txt, a project of its
# own built with clang under ASan + UBSan in build/fuzz). Each fuzz_NAME runs for
# FUZZ_SECONDS from the seeds in tests/fuzz/seeds/NAME (if any), with
# tests/fuzz/NAME.dict (if any); new inputs go to build/fuzz/corpus-NAME, never
# the source tree.
FUZZ_BUILD := build/fuzz
FUZZ_SECONDS ?= 30
fuzz: fuzz-deps
	cmake -S tests/fuzz -B $(FUZZ_BUILD) -DCMAKE_CXX_COMPILER=clang++
	cmake --build $(FUZZ_BUILD) -j$(JOBS)
	@set -e; for f in $(FUZZ_BUILD)/fuzz_*; do \
	  name=$${f##*/fuzz_}; mkdir -p $(FUZZ_BUILD)/corpus-$$name; \
	  dict=""; [ -f tests/fuzz/$$name.dict ] && dict="-dict=tests/fuzz/$$name.dict"; \
	  seeds=""; [ -d tests/fuzz/seeds/$$name ] && seeds="tests/fuzz/seeds/$$name"; \
	  echo "fuzz_$$name for $(FUZZ_SECONDS) s"; \
	  $$f -max_total_time=$(FUZZ_SECONDS) -max_len=4096 $$dict -print_final_stats=1 \
	    $(FUZZ_BUILD)/corpus-$$name $$seeds; \
	done

# The C++ sources in the project's style (.clang-format); format-check changes nothing.
FORMAT_SOURCES = $$(git ls-files '*.cpp' '*.h')
format: format-deps
	clang-format -i $(FORMAT_SOURCES)
format-check: format-deps
	clang-format --dry-run --Werror $(FORMAT_SOURCES)

fixtures: fixture-deps
	/usr/bin/python3 tests/fixtures/make_metric_fixtures.py

clean:
	rm -rf build out
