# UI tests. Controllers and the mesh conversion run anywhere (QT_QPA_PLATFORM=offscreen, no
# OpenGL); the render tests need an X display with OpenGL (the suite runs them under
# xvfb-run with Mesa) and skip with a message when DISPLAY is unset.
find_package(Qt5 5.15 REQUIRED COMPONENTS Test)

handey_add_test(NAME handey_test_ui_controllers GTEST
  SOURCES controllers/workcell_controller_test.cpp controllers/recent_files_test.cpp
          controllers/message_log_test.cpp
  LIBS handey::ui Qt5::Test
  LABELS "ui"
  ENV "QT_QPA_PLATFORM=offscreen")

handey_add_test(NAME handey_test_ui_mesh GTEST
  SOURCES render/polydata_test.cpp
  LIBS handey::ui
  LABELS "ui")

handey_add_test(NAME handey_test_ui_render GTEST
  SOURCES render/scene_renderer_test.cpp
  LIBS handey::ui
  LABELS "render")

# Runs the real `handey` program (--screenshot, --help, a bad scene).
handey_add_test(NAME handey_test_ui_app GTEST
  SOURCES app/handey_app_test.cpp
  LIBS handey::ui
  LABELS "render")
target_compile_definitions(handey_test_ui_app PRIVATE HANDEY_GUI_PATH="$<TARGET_FILE:handey>")
add_dependencies(handey_test_ui_app handey)

# The main window's wiring (needs an X display: the VTK view makes an OpenGL context).
handey_add_test(NAME handey_test_ui_window GTEST
  SOURCES widgets/main_window_test.cpp
  LIBS handey::ui Qt5::Test
  LABELS "render")

# The relation and plan panels' logic, without a window.
handey_add_test(NAME handey_test_ui_relations GTEST
  SOURCES controllers/relation_controller_test.cpp
  LIBS handey::ui Qt5::Test
  LABELS "ui"
  ENV "QT_QPA_PLATFORM=offscreen")

handey_add_test(NAME handey_test_ui_plan GTEST
  SOURCES controllers/plan_controller_test.cpp controllers/one_world_test.cpp
  LIBS handey::ui Qt5::Test
  LABELS "ui"
  ENV "QT_QPA_PLATFORM=offscreen")

# The perception panel's controller (depth in false colour, segments, matched model edges).
handey_add_test(NAME handey_test_ui_perception GTEST
  SOURCES controllers/perception_controller_test.cpp widgets/depth_view_test.cpp
  LIBS handey::ui Qt5::Test
  LABELS "ui"
  ENV "QT_QPA_PLATFORM=offscreen")

# The task and plan dock bound to its controllers (plans and executes the Figure-1 task).
handey_add_test(NAME handey_test_ui_task_panel GTEST
  SOURCES widgets/task_panel_test.cpp
  LIBS handey::ui Qt5::Test
  LABELS "ui"
  ENV "QT_QPA_PLATFORM=offscreen")

# The 3-D view's interaction: hover, click and drag, right click, the relations' ghost,
# arrows and conflicts, playback, markers. Needs an X display.
handey_add_test(NAME handey_test_ui_view GTEST
  SOURCES widgets/workcell_view_test.cpp
  LIBS handey::ui Qt5::Test
  LABELS "render")

# Image regression of the Figure-1 Home view and of the depth view against
# tests/ui/baselines/*.png (tolerance and HANDEY_UPDATE_BASELINES=1 in
# the test's header). The 3-D image needs an X display.
handey_add_test(NAME handey_test_ui_images GTEST
  SOURCES render/image_regression_test.cpp
  LIBS handey::ui
  LABELS "render"
  ENV "QT_QPA_PLATFORM=offscreen")
target_compile_definitions(handey_test_ui_images PRIVATE
  HANDEY_BASELINE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/baselines")

# The operating modes: the controller (mode, checklist) and the Mode dock's pages.
handey_add_test(NAME handey_test_ui_modes GTEST
  SOURCES controllers/mode_controller_test.cpp widgets/mode_panel_test.cpp
  LIBS handey::ui Qt5::Test
  LABELS "ui"
  ENV "QT_QPA_PLATFORM=offscreen")

# The scripted end-to-end session: the Figure-2 relations stated by clicks
# in the 3-D view, plan, approve, execute, A at its final place. Needs an X display.
handey_add_test(NAME handey_test_ui_end_to_end GTEST
  SOURCES app/end_to_end_test.cpp
  LIBS handey::ui Qt5::Test
  LABELS "render")

# Teleoperation (GUI side): the jog, gripper and monitor controller; the jog panel
# (press and hold, keys) and the alarm panel.
handey_add_test(NAME handey_test_ui_teleop GTEST
  SOURCES controllers/teleop_controller_test.cpp widgets/teleop_panel_test.cpp
  LIBS handey::ui Qt5::Test
  LABELS "ui"
  ENV "QT_QPA_PLATFORM=offscreen")

# The workstation's robot link: connect, execute, a controller killed
# mid-motion, reconnect, against separate handey-robotd processes.
handey_add_test(NAME handey_test_ui_robot GTEST
  SOURCES controllers/robot_connection_test.cpp
  LIBS handey::ui Qt5::Test
  LABELS "ui"
  ENV "QT_QPA_PLATFORM=offscreen")

# Autosave and crash recovery: the recovery file written only on change,
# a crashed session restored by a second controller, a clean exit, a damaged file.
handey_add_test(NAME handey_test_ui_autosave GTEST
  SOURCES controllers/autosave_controller_test.cpp
  LIBS handey::ui Qt5::Test
  LABELS "ui"
  ENV "QT_QPA_PLATFORM=offscreen")
# The window's recovery bar (Restore, Discard) and its own autosave. Needs an X display.
handey_add_test(NAME handey_test_ui_recovery GTEST
  SOURCES widgets/recovery_bar_test.cpp
  LIBS handey::ui Qt5::Test
  LABELS "render")
