// SPDX-License-Identifier: MIT
// libacceld's zero reference (level, level_zero, level_clear), steady readings (read with average_s)
// and the ALARM objects of a watch: each object read whole by member name into its fixed structure.
#define _GNU_SOURCE // locale_t, as in acceld.c
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "client.h"

// ----- members ----------------------------------------------------------------------------------

// Strings handed out with one answer, kept one after another in c->strings until the next call.
struct strings {
    struct acceld_client* c;
    size_t used;
};

// A string member decoded into the handle ("" when absent); -EPROTO when it is there but no string.
static int take_string(struct strings* st, struct acceld_span obj, const char* key, const char** out)
{
    struct acceld_span v, s;
    *out = "";
    const int found = acceld_line_find(obj, key, &v);
    if (found <= 0)
        return found;
    if (!acceld_value_string(v, &s))
        return -EPROTO;
    char* at = st->c->strings + st->used;
    st->used += acceld_line_string(s, at, sizeof st->c->strings - st->used) + 1;
    if (st->used > sizeof st->c->strings)
        st->used = sizeof st->c->strings;
    *out = at;
    return 1;
}

struct number_member {
    const char* key;
    double* out;
};

// Each of the members is a finite number (0), or one is missing or malformed (-EPROTO).
static int take_numbers(struct acceld_span obj, locale_t loc, const struct number_member* m, size_t count)
{
    for (size_t i = 0; i < count; ++i) {
        struct acceld_span v;
        if (acceld_line_find(obj, m[i].key, &v) != 1 || !acceld_value_double(v, loc, m[i].out))
            return -EPROTO;
    }
    return 0;
}

// A member that may be absent: 0 when absent, 1 when present and well-formed, -EPROTO otherwise.
static int take_bool(struct acceld_span obj, const char* key, int* out)
{
    struct acceld_span v;
    *out = 0;
    const int found = acceld_line_find(obj, key, &v);
    if (found <= 0)
        return found;
    return acceld_value_bool(v, out) ? 1 : -EPROTO;
}

// ----- the zero reference -----------------------------------------------------------------------

// An {"pitch":..,"roll":..,"pitch_se":..,"roll_se":..} member: 0 absent, 1 read, -EPROTO.
static int take_angles(struct acceld_span obj, const char* key, locale_t loc, double* pitch, double* roll,
    double* pitch_se, double* roll_se)
{
    struct acceld_span v;
    const int found = acceld_line_find(obj, key, &v);
    if (found <= 0)
        return found;
    const struct number_member m[]
        = { { "pitch", pitch }, { "roll", roll }, { "pitch_se", pitch_se }, { "roll_se", roll_se } };
    return take_numbers(v, loc, m, sizeof m / sizeof m[0]) == 0 ? 1 : -EPROTO;
}

// The LEVEL in text[0, n), its line kept as reference->json: 0, -EPROTO, -ENOMEM.
static int reference_from(struct acceld_client* c, const char* text, size_t n, struct acceld_reference* out)
{
    memset(out, 0, sizeof *out);
    for (int i = 0; i < 3; ++i)
        out->rotation[i][i] = 1;
    const struct acceld_span obj = { text, n };
    struct strings st = { c, 0 };
    int applies, saved;
    if (take_bool(obj, "reference", &applies) != 1 || take_bool(obj, "saved", &saved) < 0)
        return -EPROTO;
    int method;
    if ((method = take_string(&st, obj, "method", &out->method)) < 0
        || take_string(&st, obj, "created", &out->created) < 0
        || take_string(&st, obj, "made_under", &out->made_under) < 0
        || take_string(&st, obj, "path", &out->path) < 0 || take_string(&st, obj, "report", &out->report) < 0)
        return -EPROTO;
    const int offset = take_angles(obj, "offset", c->c_locale, &out->offset_pitch, &out->offset_roll,
        &out->offset_pitch_se, &out->offset_roll_se);
    const int surface = take_angles(obj, "surface", c->c_locale, &out->surface_pitch, &out->surface_roll,
        &out->surface_pitch_se, &out->surface_roll_se);
    struct acceld_span v;
    const int rotation = acceld_line_find(obj, "rotation", &v);
    if (offset < 0 || surface < 0 || rotation < 0
        || (rotation == 1 && !acceld_value_matrix3(v, c->c_locale, out->rotation)))
        return -EPROTO;
    const int apart = acceld_line_find(obj, "placements_apart", &v);
    if (apart < 0 || (apart == 1 && !acceld_value_double(v, c->c_locale, &out->placements_apart)))
        return -EPROTO;
    out->flags = (applies ? ACCELD_REFERENCE_APPLIES : 0u) | (saved ? ACCELD_REFERENCE_SAVED : 0u)
        | (method == 1 && offset == 1 && rotation == 1 ? ACCELD_REFERENCE_RECORDED : 0u)
        | (surface == 1 && apart == 1 ? ACCELD_REFERENCE_SURFACE : 0u);
    return keep_reply(c, text, n, &out->json) < 0 ? -ENOMEM : 0;
}

// A request answered by LEVEL, into *reference when it is not NULL.
static int level_request(struct acceld_client* c, const char* request, size_t n,
    struct acceld_reference* reference, int timeout_ms)
{
    char* text;
    size_t len;
    const int r = transact(c, request, n, "LEVEL", timeout_ms, &text, &len);
    if (r != 0 || !reference)
        return r;
    return reference_from(c, text, len, reference);
}

ACCELD_EXPORT int acceld_level(
    struct acceld_client* client, struct acceld_reference* reference, int timeout_ms)
{
    if (!client || !reference)
        return -EINVAL;
    static const char request[] = "{\"cmd\":\"level\"}";
    return level_request(client, request, sizeof request - 1, reference, timeout_ms);
}

ACCELD_EXPORT int acceld_level_clear(
    struct acceld_client* client, struct acceld_reference* reference, int timeout_ms)
{
    if (!client)
        return -EINVAL;
    static const char request[] = "{\"cmd\":\"level_clear\"}";
    return level_request(client, request, sizeof request - 1, reference, timeout_ms);
}

ACCELD_EXPORT int acceld_level_zero(struct acceld_client* client, const char* method,
    acceld_progress_fn progress, void* user, struct acceld_reference* reference)
{
    if (!client)
        return -EINVAL;
    char request[128];
    int n;
    if (method && *method) {
        // Method names are plain words; anything else is the caller's mistake, not the daemon's to judge.
        for (const char* p = method; *p; ++p)
            if (!((*p >= 'a' && *p <= 'z') || *p == '_'))
                return -EINVAL;
        n = format_request(
            client, request, sizeof request, "{\"cmd\":\"level_zero\",\"method\":\"%s\"}", method);
    } else {
        n = format_request(client, request, sizeof request, "{\"cmd\":\"level_zero\"}");
    }
    if (n < 0)
        return n;
    char* text;
    size_t len;
    const int r = run_session(
        client, request, (size_t)n, "LEVEL", "{\"cmd\":\"level_cancel\"}\n", progress, user, &text, &len);
    if (r != 0 || !reference)
        return r;
    return reference_from(client, text, len, reference);
}

// ----- steady readings --------------------------------------------------------------------------

ACCELD_EXPORT int acceld_read_steady(
    struct acceld_client* client, double seconds, struct acceld_steady* steady, int timeout_ms)
{
    if (!client || !steady || !isfinite(seconds))
        return -EINVAL;
    struct acceld_client* c = client;
    char request[96];
    const int n
        = format_request(c, request, sizeof request, "{\"cmd\":\"read\",\"average_s\":%.17g}", seconds);
    if (n < 0)
        return n;
    char* text;
    size_t len;
    int r = transact(c, request, (size_t)n, "STEADY", timeout_ms, &text, &len);
    if (r != 0)
        return r;
    memset(steady, 0, sizeof *steady);
    const struct acceld_span obj = { text, len };
    const struct number_member m[] = { { "average_s", &steady->average_s },
        { "duration_s", &steady->duration_s }, { "effective_samples", &steady->effective_samples },
        { "mono", &steady->mono }, { "end_mono", &steady->end_mono }, { "pitch", &steady->pitch },
        { "roll", &steady->roll }, { "inclination", &steady->inclination }, { "pitch_se", &steady->pitch_se },
        { "roll_se", &steady->roll_se }, { "inclination_se", &steady->inclination_se } };
    const struct number_member frame[] = { { "frame_pitch", &steady->frame_pitch },
        { "frame_roll", &steady->frame_roll }, { "frame_inclination", &steady->frame_inclination } };
    struct acceld_span v;
    int calibrated, reference, still;
    if (take_numbers(obj, c->c_locale, m, sizeof m / sizeof m[0]) != 0
        || acceld_line_find(obj, "samples", &v) != 1 || !acceld_value_count(v, &steady->samples)
        || acceld_line_find(obj, "g", &v) != 1 || !acceld_value_vec3(v, c->c_locale, steady->g)
        || take_bool(obj, "calibrated", &calibrated) != 1 || take_bool(obj, "reference", &reference) != 1
        || take_bool(obj, "still", &still) != 1)
        return -EPROTO;
    const int has_frame = acceld_line_find(obj, "frame_pitch", &v);
    if (has_frame < 0 || (has_frame == 1 && take_numbers(obj, c->c_locale, frame, 3) != 0))
        return -EPROTO;
    struct strings st = { c, 0 };
    if (take_string(&st, obj, "message", &steady->message) < 0)
        return -EPROTO;
    steady->flags = (still ? ACCELD_STEADY_STILL : 0u) | (calibrated ? ACCELD_STEADY_CALIBRATED : 0u)
        | (reference ? ACCELD_STEADY_REFERENCE : 0u) | (has_frame == 1 ? ACCELD_STEADY_FRAME_ANGLES : 0u);
    return 0;
}

// ----- alarms -----------------------------------------------------------------------------------

int alarm_from_line(const struct acceld_client* c, const char* text, size_t n, struct acceld_alarm* alarm)
{
    memset(alarm, 0, sizeof *alarm);
    const struct acceld_span obj = { text, n };
    struct acceld_span v, s;
    if (acceld_line_find(obj, "limit", &v) != 1 || !acceld_value_string(v, &s))
        return -EPROTO;
    acceld_line_string(s, alarm->limit, sizeof alarm->limit);
    if (acceld_line_find(obj, "angle", &v) != 1 || !acceld_value_string(v, &s))
        return -EPROTO;
    acceld_line_string(s, alarm->angle, sizeof alarm->angle);
    if (acceld_line_find(obj, "state", &v) != 1 || !acceld_value_string(v, &s))
        return -EPROTO;
    char state[16];
    acceld_line_string(s, state, sizeof state);
    alarm->state = strcmp(state, "raised") == 0 ? ACCELD_ALARM_RAISED
        : strcmp(state, "clear") == 0           ? ACCELD_ALARM_CLEAR
                                                : ACCELD_ALARM_UNKNOWN;
    int change;
    if (acceld_line_find(obj, "threshold", &v) != 1 || !acceld_value_double(v, c->c_locale, &alarm->threshold)
        || take_bool(obj, "change", &change) != 1)
        return -EPROTO;
    // The deciding sample's members come together, or not at all (state unknown).
    const int decided = acceld_line_find(obj, "seq", &v);
    if (decided < 0)
        return -EPROTO;
    if (decided == 1) {
        const struct number_member m[]
            = { { "time", &alarm->time }, { "mono", &alarm->mono }, { "value", &alarm->value } };
        if (!acceld_value_count(v, &alarm->seq) || take_numbers(obj, c->c_locale, m, 3) != 0)
            return -EPROTO;
    }
    alarm->flags = (change ? ACCELD_ALARM_CHANGE : 0u) | (decided == 1 ? ACCELD_ALARM_DECIDED : 0u);
    return 0;
}
