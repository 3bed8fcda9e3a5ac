# The control app's page (TypeScript, three.js, uPlot; Vite). `cmake --build` runs
# `npm ci` when package-lock.json changed and `vite build` into <build>/share/ocelli/web,
# where the ocelli binary (<build>/bin/ocelli) looks for it (../share/ocelli/web).
find_program(OCELLI_NPM npm REQUIRED)  # scripts/install-deps
file(GLOB_RECURSE OCELLI_WEB_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*)
set(OCELLI_WEB_OUT ${CMAKE_BINARY_DIR}/share/ocelli/web)
# Outside the page's folder, which every build empties.
set(OCELLI_WEB_MODULES_STAMP ${CMAKE_CURRENT_BINARY_DIR}/npm-ci.stamp)
add_custom_command(
  OUTPUT ${OCELLI_WEB_MODULES_STAMP}
  COMMAND ${OCELLI_NPM} ci --no-audit --no-fund --loglevel=error
  COMMAND ${CMAKE_COMMAND} -E touch ${OCELLI_WEB_MODULES_STAMP}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json ${CMAKE_CURRENT_SOURCE_DIR}/package.json
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  COMMENT "web: npm ci"
  VERBATIM)
add_custom_command(
  OUTPUT ${OCELLI_WEB_OUT}/index.html
  COMMAND ${CMAKE_COMMAND} -E env OCELLI_WEB_OUT=${OCELLI_WEB_OUT} ${OCELLI_NPM} run build --silent
  DEPENDS ${OCELLI_WEB_MODULES_STAMP} ${OCELLI_WEB_SRCS} ${CMAKE_CURRENT_SOURCE_DIR}/index.html
          ${CMAKE_CURRENT_SOURCE_DIR}/vite.config.ts ${CMAKE_CURRENT_SOURCE_DIR}/tsconfig.json
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  COMMENT "web: type check and build the page into ${OCELLI_WEB_OUT}"
  VERBATIM)
add_custom_target(ocelli_web ALL DEPENDS ${OCELLI_WEB_OUT}/index.html)
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/share/ocelli)
