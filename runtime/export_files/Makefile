# @MODEL@: mechgen export (@PRECISION@). Plain make: lib@MODEL@.a, the example, install under PREFIX.
CC ?= cc
AR ?= ar
CFLAGS ?= -std=c99 -O2 -Wall -Wextra
PREFIX ?= /usr/local
SOURCES := @SOURCES@
HEADERS := @HEADERS@
OBJECTS := $(SOURCES:.c=.o)

.PHONY: all install clean
all: lib@MODEL@.a $(if $(wildcard example.c),@MODEL@_example)

lib@MODEL@.a: $(OBJECTS)
	$(AR) rcs $@ $(OBJECTS)

%.o: %.c $(HEADERS)
	$(CC) $(CFLAGS) -c $< -o $@

@MODEL@_example: example.c lib@MODEL@.a
	$(CC) $(CFLAGS) example.c lib@MODEL@.a -lm -o $@

@MODEL@.pc: @MODEL@.pc.in
	sed -e "s|@CMAKE_INSTALL_PREFIX@|$(PREFIX)|" -e "s|@CMAKE_INSTALL_FULL_LIBDIR@|$(PREFIX)/lib|" \
	    -e "s|@CMAKE_INSTALL_FULL_INCLUDEDIR@|$(PREFIX)/include|" $< > $@

install: lib@MODEL@.a @MODEL@.pc
	mkdir -p $(DESTDIR)$(PREFIX)/lib/pkgconfig $(DESTDIR)$(PREFIX)/include/@MODEL@
	cp lib@MODEL@.a $(DESTDIR)$(PREFIX)/lib/
	cp $(HEADERS) $(DESTDIR)$(PREFIX)/include/@MODEL@/
	cp @MODEL@.pc $(DESTDIR)$(PREFIX)/lib/pkgconfig/

clean:
	rm -f $(OBJECTS) lib@MODEL@.a @MODEL@_example @MODEL@.pc
