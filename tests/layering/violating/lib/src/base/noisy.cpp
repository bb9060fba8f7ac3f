// Prints from the core: the silence check must refuse it.
#include <cstdio>
void noisy() {
  std::fprintf(stderr, "hello\n");
}
