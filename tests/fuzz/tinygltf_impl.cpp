// tinygltf's implementation, compiled from Debian's header into the fuzz library with the fuzz
// flags, so its parsing code is instrumented (coverage, ASan, UBSan) like ours. The normal build
// links Debian's prebuilt libtinygltf.so instead, which the sanitizers cannot see into. The
// defines match the shared library's (stb_image from libstb; images are never decoded by MeldRT,
// which installs its own image loader).
#define TINYGLTF_IMPLEMENTATION
#include <tiny_gltf.h>
