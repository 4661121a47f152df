# campos_embed_files(OUTPUT file.cpp FUNCTION Name BASE dir FILES a/b.html c.xml ...)
# Writes a C++ file defining
#   std::optional<std::string_view> campos::server::Name(std::string_view path)
# that returns the contents of each file (by its path under BASE), so that the binary carries its
# demo data and needs no folder beside it at run time. Runs at configure time; each file is a
# configure dependency, so editing one re-runs CMake.
include(${CMAKE_CURRENT_LIST_DIR}/embed_text.cmake)

function(campos_embed_files)
  cmake_parse_arguments(ARG "" "OUTPUT;FUNCTION;BASE" "FILES" ${ARGN})
  foreach(file IN LISTS ARG_FILES)
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${ARG_BASE}/${file}")
  endforeach()
  campos_embed_lookup(OUTPUT "${ARG_OUTPUT}" FUNCTION "${ARG_FUNCTION}" BASE "${ARG_BASE}"
                      FILES ${ARG_FILES} SOURCE "cmake/embed_files.cmake")
endfunction()
