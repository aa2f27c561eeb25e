/* Compiled as C99: the header must be plain C, and a C host must be able to call it. */
#include "urbandict.h"

#include <stdio.h>
#include <string.h>

static int heard_warnings = 0;

static void on_log(int level, const char *message, void *user_data) {
  (void)message;
  (void)user_data;
  if (level == UD_LOG_WARNING) ++heard_warnings;
}

int main(void) {
  ud_context *ctx = NULL;
  char *json = NULL;
  int rc;
  if (ud_version_number() != UD_VERSION_NUMBER || strcmp(ud_version(), UD_VERSION) != 0) {
    fprintf(stderr, "header %s and library %s disagree\n", UD_VERSION, ud_version());
    return 1;
  }
  if (ud_abi_version() != UD_ABI_VERSION) return 1;
  if (ud_context_new(&ctx) != UD_OK || ctx == NULL) return 1;
  rc = ud_algorithms_json(ctx, &json);
  if (rc != UD_OK || json == NULL || strstr(json, "\"build\"") == NULL) return 1;
  ud_free(json);
  rc = ud_run(ctx, "{\"algorithm\": \"nonsense\", \"parameters\": {}}", NULL, NULL, &json);
  if (rc != UD_BAD_REQUEST || json != NULL || strlen(ud_errmsg(ctx)) == 0) return 1;
  if (UD_ABI_VERSION < 2) return 1;
  if (ud_set_log_callback(ctx, on_log, NULL) != UD_OK || ud_set_threads(ctx, 1) != UD_OK) return 1;
  if (ud_set_threads(ctx, -1) != UD_MISUSE || ud_set_log_callback(NULL, on_log, NULL) != UD_MISUSE) return 1;
  rc = ud_check_request(ctx, "{\"algorithm\": \"inspect\", \"parameters\": {\"parcels\": \"/nowhere/x.gpkg\"}}");
  if (rc != UD_INPUT_OPEN || strstr(ud_errmsg(ctx), "does not exist") == NULL) return 1;
  if (ud_check_request(ctx, NULL) != UD_MISUSE) return 1;
  if (ud_cancel(ctx) != UD_OK) return 1;
  rc = ud_run(ctx, "{\"algorithm\": \"inspect\", \"parameters\": {\"parcels\": \"/nowhere/x.gpkg\"}}", NULL, NULL, NULL);
  if (rc != UD_INTERRUPTED) return 1; /* a cancel before the run cancels it */
  if (heard_warnings != 0) return 1;
  ud_context_free(ctx);
  ud_context_free(NULL);
  ud_free(NULL);
  printf("C99 client ok: urbandict %s, ABI %d\n", ud_version(), ud_abi_version());
  return 0;
}
