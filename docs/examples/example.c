/* example.c: build the dictionary of a parcel + building GeoPackage through the C ABI. */
#include <stdio.h>

#include "urbandict.h"

/* GDAL-style progress: return non-zero to go on, 0 to cancel the run. */
static int on_progress(double complete, const char *message, void *user_data) {
  (void)user_data;
  fprintf(stderr, "%3.0f%%  %s\n", complete * 100.0, message ? message : "");
  return 1;
}

int main(int argc, char **argv) {
  const char *input = argc > 1 ? argv[1] : "sample_gpkg/bubenec.gpkg";
  const char *output = argc > 2 ? argv[2] : "/tmp/example_bubenec.gpkg";
  char request[8192];
  ud_context *ctx = NULL;
  char *report = NULL;
  int status;

  if (ud_abi_version() != UD_ABI_VERSION || ud_version_number() != UD_VERSION_NUMBER)
    fprintf(stderr, "note: built against urbandict %s, running with %s\n", UD_VERSION, ud_version());

  status = ud_context_new(&ctx);
  if (status != UD_OK) {
    fprintf(stderr, "ud_context_new: %s\n", ud_errstr(status));
    return 1;
  }

  /* Paths go into the JSON text unescaped here: keep them free of '"' and '\'. */
  snprintf(request, sizeof request,
           "{\"algorithm\": \"build\", \"parameters\": {"
           "\"parcels\": \"%s\", \"parcels_layer\": \"plots\", "
           "\"buildings\": \"%s\", \"buildings_layer\": \"buildings\", "
           "\"eps\": 1.0, \"output\": \"%s\", \"overwrite\": true}}",
           input, input, output);

  status = ud_run(ctx, request, on_progress, NULL, &report);
  if (status != UD_OK) {
    /* The message belongs to ctx: read it before ud_context_free(). */
    fprintf(stderr, "ud_run failed: %s (status %d): %s\n", ud_errstr(status), status, ud_errmsg(ctx));
    ud_context_free(ctx);
    return 1;
  }
  fputs(report, stdout); /* the JSON report, schemas/v1/report.schema.json */
  fputc('\n', stdout);
  ud_free(report);       /* the report belongs to the caller */
  ud_context_free(ctx);
  return 0;
}
