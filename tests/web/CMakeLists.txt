# The control app end to end: Debian's Chromium, headless, through playwright-core (a dev
# dependency of web/), against `ocelli demo`. Screenshots of every panel and the
# measured figures (metrics.json) go to <build>/web-e2e. Node and Chromium come from
# scripts/install-deps.
find_program(OCELLI_NODE node REQUIRED)
find_program(OCELLI_CHROMIUM chromium REQUIRED)
add_test(NAME web/e2e_test
         COMMAND ${OCELLI_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/e2e.mjs
                 --ocelli $<TARGET_FILE:ocelli> --out ${CMAKE_BINARY_DIR}/web-e2e
         WORKING_DIRECTORY ${CMAKE_BINARY_DIR}/test-cwd)
# Chromium's software rendering takes both cores for a minute; the multi-process cluster
# tests time their nodes against deadlines, so the two never run side by side.
set_tests_properties(web/e2e_test PROPERTIES TIMEOUT 900 RESOURCE_LOCK cpu_heavy
                     ENVIRONMENT "OCELLI_CHROMIUM=${OCELLI_CHROMIUM}")
