# Browser tests (issue 6): the web client in Debian's Chromium (headless, driven by playwright-core,
# IWER emulating a Meta Quest 3), each test against its own real embody-server on an ephemeral port.
# Screenshots land in ${CMAKE_BINARY_DIR}/browser/. Skipped (not failed) without node, Chromium or
# node_modules (scripts/setup installs them).
find_program(NODE_EXECUTABLE node)
find_program(CHROMIUM_EXECUTABLE NAMES chromium chromium-browser)

set(_browser_tests vr desktop reconnect hands calibration upload people voice)
set(_skip_reason "")
if(NOT NODE_EXECUTABLE)
  set(_skip_reason "node not found (apt-get install nodejs)")
elseif(NOT CHROMIUM_EXECUTABLE)
  set(_skip_reason "chromium not found (apt-get install chromium)")
endif()
if(_skip_reason)
  message(STATUS "browser tests will be skipped: ${_skip_reason}")
endif()

foreach(_t IN LISTS _browser_tests)
  if(_skip_reason)
    add_test(NAME browser_${_t}
             COMMAND /bin/sh -c "echo 'SKIPPED browser_${_t}: ${_skip_reason}'; exit 77")
    set_tests_properties(browser_${_t} PROPERTIES SKIP_RETURN_CODE 77 LABELS browser)
  else()
    add_test(NAME browser_${_t}
             COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/run.mjs ${_t}.test.mjs
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(browser_${_t} PROPERTIES
      SKIP_RETURN_CODE 77
      TIMEOUT 120
      LABELS browser
      RESOURCE_LOCK embody_browser
      PROCESSORS 2
      ENVIRONMENT "EMBODY_SERVER_BIN=$<TARGET_FILE:embody-server>;EMBODY_CHROMIUM=${CHROMIUM_EXECUTABLE};EMBODY_BROWSER_OUT=${CMAKE_BINARY_DIR}/browser")
  endif()
endforeach()

# Two servers, four uploads and three page loads on software GL: more than the others need.
set_tests_properties(browser_upload PROPERTIES TIMEOUT 200)

# The client's pure modules (snapshot interpolation) under node alone: no browser, no server.
if(NODE_EXECUTABLE)
  add_test(NAME browser_client_interpolation
           COMMAND ${NODE_EXECUTABLE} --test ${CMAKE_CURRENT_SOURCE_DIR}/interpolation.test.mjs)
  set_tests_properties(browser_client_interpolation PROPERTIES LABELS browser TIMEOUT 30)
  # Hand tracking -> finger curls on IWER's hand poses (and the pinch fixture the C++ tests read).
  add_test(NAME browser_client_hand_curls
           COMMAND ${NODE_EXECUTABLE} --test ${CMAKE_CURRENT_SOURCE_DIR}/hand_curls.test.mjs
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(browser_client_hand_curls PROPERTIES LABELS browser TIMEOUT 30)
  # The avatar upload's request, refusals and report text (assets/web/js/avatar-upload.js).
  add_test(NAME browser_client_avatar_upload
           COMMAND ${NODE_EXECUTABLE} --test ${CMAKE_CURRENT_SOURCE_DIR}/avatar_upload.test.mjs
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(browser_client_avatar_upload PROPERTIES LABELS browser TIMEOUT 30)
  # The VR calibration step's T detection and its state machine on a clock.
  add_test(NAME browser_client_calibration
           COMMAND ${NODE_EXECUTABLE} --test ${CMAKE_CURRENT_SOURCE_DIR}/calibration_detect.test.mjs
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(browser_client_calibration PROPERTIES LABELS browser TIMEOUT 30)
  # The voice playout schedule (jitter buffer) on made-up arrivals.
  add_test(NAME browser_client_voice_jitter
           COMMAND ${NODE_EXECUTABLE} --test ${CMAKE_CURRENT_SOURCE_DIR}/voice_jitter.test.mjs
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(browser_client_voice_jitter PROPERTIES LABELS browser TIMEOUT 30)
endif()
