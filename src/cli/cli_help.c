/* folia help scene SECTION: one section of the scene reference for a terminal (the
 * Markdown table of `folia help scene` is the README's). */
#include <stdio.h>
#include <string.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include "cli.h"
#include "folia/scene.h"

/* The terminal's width when stdout is one, else 80; kept in [60, 120] to stay readable. */
static int text_width(void)
{
    struct winsize ws;
    int w = isatty(STDOUT_FILENO) && ioctl(STDOUT_FILENO, TIOCGWINSZ, &ws) == 0 && ws.ws_col > 0 ? ws.ws_col : 80;
    return w < 60 ? 60 : w > 120 ? 120 : w;
}

/* text from column `indent` on, broken at spaces before `width` */
static void wrap(const char *text, int indent, int width)
{
    const char *s = text;
    while (*s) {
        int room = width - indent;
        size_t n = strlen(s);
        if ((int)n > room) { /* the last space that fits, else the first after */
            size_t cut = (size_t)room;
            while (cut > 0 && s[cut] != ' ')
                cut--;
            if (cut == 0)
                cut = strcspn(s, " ");
            n = cut;
        }
        printf("%*s%.*s\n", indent, "", (int)n, s);
        s += n;
        while (*s == ' ')
            s++;
    }
}

int fol_cli_help_scene_section(const char *section, const char *extra)
{
    if (extra) {
        fprintf(stderr, "folia help: unexpected argument '%s' (usage: folia help scene [SECTION])\n", extra);
        return 2;
    }
    const char *name = section[0] == '[' ? section + 1 : section; /* [cells] as well as cells */
    size_t len = strcspn(name, "]");
    char sections[256] = "";
    int shown = 0, width = text_width();
    for (size_t i = 0; i < fol_scene_param_count(); i++) {
        fol_param_doc d;
        fol_scene_param_doc(i, &d);
        if (!strstr(sections, d.section)) { /* the sections in table order, for the error */
            size_t used = strlen(sections);
            snprintf(sections + used, sizeof sections - used, "%s%s", used ? ", " : "", d.section);
        }
        if (strlen(d.section) != len || strncmp(d.section, name, len))
            continue;
        if (!shown++)
            printf("[%s]\n", d.section);
        char head[512];
        snprintf(head, sizeof head, "%s = %s  (%s%s%s; %s)", d.key, d.def[0] ? d.def : "(required)", d.type,
                 d.unit[0] ? ", " : "", d.unit, d.range);
        wrap(head, 2, width);
        wrap(d.doc, 6, width);
    }
    if (!shown) {
        fprintf(stderr, "folia help: no scene section [%.*s]; sections are %s\n", (int)len, name, sections);
        return 2;
    }
    return 0;
}
