# Builds build/softrast. Equivalent without make:
#   mkdir -p build && cc -O2 -std=c99 -Wall -o build/softrast src/softrast.c src/json.c -lm
CC ?= cc
CFLAGS ?= -O2 -std=c99 -Wall -Wextra
SOURCES = src/softrast.c src/json.c

build/softrast: $(SOURCES) src/json.h
	mkdir -p build
	$(CC) $(CFLAGS) -o $@ $(SOURCES) -lm

clean:
	rm -rf build

.PHONY: clean
