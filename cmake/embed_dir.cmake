# cmake -DDIR=dir -DOUTPUT=file.cpp -DFUNCTION=Name -P embed_dir.cmake
# Run at build time (the dashboard is built then): writes a C++ file defining
#   std::optional<std::string_view> campos::server::Name(std::string_view path)
# that returns the contents of every file under DIR by its path relative to DIR ("index.html",
# "assets/index-1a2b3c.js"). Only text files are taken (the dashboard's build inlines its images);
# anything else stops the build with the file's name.
include(${CMAKE_CURRENT_LIST_DIR}/embed_text.cmake)
if(NOT DIR OR NOT OUTPUT OR NOT FUNCTION)
  message(FATAL_ERROR "embed_dir.cmake needs DIR, OUTPUT and FUNCTION")
endif()
file(GLOB_RECURSE files RELATIVE "${DIR}" "${DIR}/*")
list(SORT files)
foreach(file IN LISTS files)
  if(NOT file MATCHES "\\.(html|js|mjs|css|svg|json|txt|map|webmanifest)$")
    message(FATAL_ERROR "embed_dir.cmake: '${file}' is not a text file campos can embed")
  endif()
endforeach()
campos_embed_lookup(OUTPUT "${OUTPUT}" FUNCTION "${FUNCTION}" BASE "${DIR}" FILES ${files}
                    SOURCE "cmake/embed_dir.cmake from the built dashboard")
