# reglab's build: installs the MJCF assets inside the `labs` package of the
# wheel, so an installed (not only editable) reglab finds them.
cmake_minimum_required(VERSION 3.18)
project(reglab LANGUAGES NONE)

install(DIRECTORY assets/mjcf/ DESTINATION labs/_assets/mjcf FILES_MATCHING PATTERN "*.xml")
