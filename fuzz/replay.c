/*
 * Runs LLVMFuzzerTestOneInput once on every file named on the command line
 * (a directory: every regular file in it), without libFuzzer: the corpus
 * replay of `make test` (ctest fuzz_replay_<name>), with any compiler.
 * Exit 0 if all ran (a broken promise aborts inside the target), 1 if a
 * path could not be read or there was no input at all.
 */
#define _POSIX_C_SOURCE 200809L
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int run_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    uint8_t *buf;
    long n;
    size_t got;
    if (f == NULL || fseek(f, 0, SEEK_END) != 0 || (n = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
        fprintf(stderr, "replay: cannot read %s\n", path);
        if (f != NULL) {
            fclose(f);
        }
        return 0;
    }
    buf = (uint8_t *)malloc((size_t)n + 1);
    if (buf == NULL) {
        fclose(f);
        return 0;
    }
    got = fread(buf, 1, (size_t)n, f);
    fclose(f);
    LLVMFuzzerTestOneInput(buf, got);
    free(buf);
    return 1;
}

int main(int argc, char **argv)
{
    long ran = 0, bad = 0;
    int i;
    for (i = 1; i < argc; i++) {
        struct stat st;
        if (stat(argv[i], &st) != 0) {
            fprintf(stderr, "replay: no such path %s\n", argv[i]);
            bad++;
        } else if (S_ISDIR(st.st_mode)) {
            DIR *d = opendir(argv[i]);
            struct dirent *e;
            while (d != NULL && (e = readdir(d)) != NULL) {
                char path[4096];
                struct stat fs;
                if (e->d_name[0] == '.') {
                    continue;
                }
                snprintf(path, sizeof path, "%s/%s", argv[i], e->d_name);
                if (stat(path, &fs) == 0 && S_ISREG(fs.st_mode)) {
                    if (run_file(path)) {
                        ran++;
                    } else {
                        bad++;
                    }
                }
            }
            if (d != NULL) {
                closedir(d);
            }
        } else if (run_file(argv[i])) {
            ran++;
        } else {
            bad++;
        }
    }
    printf("replay: %ld inputs run, %ld unreadable\n", ran, bad);
    return (bad == 0 && ran > 0) ? 0 : 1;
}
