/* A program outside the project that uses the installed urbandict, found by CMake's
** find_package or by pkg-config: it checks header against library and runs one request. */
#include <stdio.h>
#include <string.h>

#include <urbandict.h>

int main(int argc, char **argv) {
  ud_context *ctx = NULL;
  char *report = NULL;
  char request[4096];
  if (argc != 2) return 2;
  if (ud_version_number() != UD_VERSION_NUMBER || ud_abi_version() != UD_ABI_VERSION) {
    fprintf(stderr, "header %s / ABI %d, library %s / ABI %d\n", UD_VERSION, UD_ABI_VERSION,
            ud_version(), ud_abi_version());
    return 1;
  }
  if (ud_context_new(&ctx) != UD_OK) return 1;
  snprintf(request, sizeof request,
           "{\"algorithm\": \"inspect\", \"parameters\": {\"parcels\": \"%s\", \"parcels_layer\": \"plots\"}}",
           argv[1]);
  if (ud_run(ctx, request, NULL, NULL, &report) != UD_OK) {
    fprintf(stderr, "%s\n", ud_errmsg(ctx));
    ud_context_free(ctx);
    return 1;
  }
  printf("urbandict %s: %s\n", ud_version(), strstr(report, "\"structures\"") ? "report ok" : "no structures");
  ud_free(report);
  ud_context_free(ctx);
  return 0;
}
